"""Linear time-invariant plants sampled at a fixed rate: :class:`LinearPlant`.

.. math::

    x_{j+1} = A_d x_j + B_d u_j, \\qquad y_j = C x_j + D u_j, \\qquad x_0 \\text{ fixed},

with ``(A_d, B_d)`` the zero-order-hold discretisation of a continuous ``(A, B)`` at ``dt``
(``A_d = e^{A dt}``, ``B_d = \\int_0^{dt} e^{A s} ds\\, B``), or given directly when
``discrete=True``. Stacking a trial gives the lifted form ``y = G u + y_free`` with ``G`` block
lower-triangular Toeplitz of the Markov parameters ``G_{jk} = C A_d^{j-k-1} B_d`` (j > k),
``G_{jj} = D``. Trajectories flatten row-major: index ``j p + i`` is output ``i`` at ``t_j``.

A trial is simulated by the recursion (``simulation="recursive"``, O(N n^2) time, O(N n)
memory) or by the lifted product ``y = G u + y_free`` (``"lifted"``: ``G`` and ``y_free``
formed on the first trial, then one O(N^2 p m) product per trial, much faster for short
horizons and many trials); both give the same output to rounding (tested to 1e-12).
``"auto"`` picks the lifted product while ``G`` takes at most :data:`LIFTED_SIMULATION_BYTES`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ilc import _validate as v
from ilc.exceptions import ILCValueError, NonFiniteError
from ilc.sampling import discretise, sample_time

SIMULATIONS = ("recursive", "lifted", "auto")

#: Largest lifted matrix ``G`` [bytes] for which ``simulation="auto"`` simulates by ``G u``.
LIFTED_SIMULATION_BYTES = 32 * 2**20


class LinearPlant:
    """A sampled LTI plant over a horizon of N samples (satisfies :class:`ilc.Plant`).

    Args:
        A: state matrix ``(n, n)``, or a python-control ``StateSpace`` (then ``B``, ``C`` are
            omitted; its ``D`` is used; a discrete system gives ``dt`` and ``discrete``).
        B: input matrix ``(n, m)``.
        C: output matrix ``(p, n)``.
        dt: sample time [s], > 0.
        N: samples per trial (t = 0, dt, ..., (N - 1) dt), >= 2.
        x0: initial state ``(n,)``, zeros by default.
        discrete: True when ``(A, B)`` are already discrete-time.
        D: feedthrough ``(p, m)``, zeros by default.
        simulation: how :meth:`simulate` runs a trial: ``"recursive"`` (default, the state
            recursion), ``"lifted"`` (``y = G u + y_free``, see the module docstring) or
            ``"auto"`` (lifted while ``G`` fits :data:`LIFTED_SIMULATION_BYTES`).

    Raises:
        ShapeError: matrices of inconsistent shapes.
        NonFiniteError: NaN/inf entries.
        ILCValueError: ``dt <= 0``, ``N < 2`` or an unknown ``simulation``.
        NonFiniteError: ``dt`` outside :data:`ilc.sampling.DT_RANGE`, or a discretisation
            ``e^{A dt}`` that overflows.
    """

    def __init__(
        self,
        A: Any,
        B: Any = None,
        C: Any = None,
        dt: float | None = None,
        N: int | None = None,
        x0: Any = None,
        discrete: bool = False,
        D: Any = None,
        simulation: str = "recursive",
    ) -> None:
        if hasattr(A, "A") and hasattr(A, "B") and hasattr(A, "C"):  # python-control StateSpace
            sys = A
            A, B, C, D = sys.A, sys.B, sys.C, sys.D
            sys_dt = getattr(sys, "dt", 0)
            if sys_dt not in (0, None, False):
                discrete = True
                if sys_dt is not True:
                    sys_dt = v.positive("A.dt", sys_dt)
                    if dt is not None and not np.isclose(v.positive("dt", dt), sys_dt):
                        raise ILCValueError(
                            f"dt: expected the discrete system's dt {sys_dt}, got {dt}", "dt"
                        )
                    dt = float(sys_dt)
        if B is None or C is None:
            raise ILCValueError("B, C: expected matrices (or a StateSpace as A), got None", "B")
        if dt is None:
            raise ILCValueError("dt: expected a sample time > 0 [s], got None", "dt")
        if N is None:
            raise ILCValueError("N: expected an integer >= 2, got None", "N")
        a = v.finite_array("A", A, ndim=2)
        n = a.shape[0]
        a = v.matrix("A", a, (n, n))
        b = v.finite_array("B", B, ndim=2)
        if b.shape[0] != n:
            raise v.ShapeError(f"B: expected {n} rows (states), got shape {b.shape}", "B")
        c = v.finite_array("C", C, ndim=2)
        if c.shape[1] != n:
            raise v.ShapeError(f"C: expected {n} columns (states), got shape {c.shape}", "C")
        if b.shape[1] == 0 or c.shape[0] == 0:
            raise v.ShapeError(
                f"B, C: expected at least one input (column of B) and one output (row of C), "
                f"got shapes {b.shape} and {c.shape}",
                "B" if b.shape[1] == 0 else "C",
            )
        m, p = b.shape[1], c.shape[0]
        d = np.zeros((p, m)) if D is None else v.matrix("D", D, (p, m))
        self._dt = sample_time(dt)
        self._n = v.as_int("N", N, minimum=2)
        self._x0 = np.zeros(n) if x0 is None else v.finite_array("x0", x0).reshape(-1)
        if self._x0.shape != (n,):
            raise v.ShapeError(f"x0: expected shape ({n},), got {np.shape(x0)}", "x0")
        self.A, self.B, self.C_cont = a, b, c
        self.discrete = v.as_flag("discrete", discrete)
        ad, bd = (a.copy(), b.copy()) if self.discrete else discretise(a, b, self._dt)
        self.Ad, self.Bd, self.C, self.D = ad, bd, c, d
        self.simulation = v.as_choice("simulation", simulation, SIMULATIONS)
        self._lifted_sim: tuple[np.ndarray, np.ndarray] | None = None  # (G, y_free), lazily
        self._lifted_unusable = False  # "auto" found G or y_free not finite

    @property
    def simulates_lifted(self) -> bool:
        """Whether :meth:`simulate` uses the lifted product (``simulation`` resolved)."""
        if self.simulation == "auto":
            if self._lifted_unusable:
                return False
            return 8 * self._n**2 * self.n_inputs * self.n_outputs <= LIFTED_SIMULATION_BYTES
        return self.simulation == "lifted"

    # -- Plant protocol ------------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Samples per trial N."""
        return self._n

    @property
    def n_inputs(self) -> int:
        """Input count m."""
        return int(self.Bd.shape[1])

    @property
    def n_outputs(self) -> int:
        """Output count p."""
        return int(self.C.shape[0])

    @property
    def n_states(self) -> int:
        """State dimension n."""
        return int(self.Ad.shape[0])

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return self._dt

    @property
    def x0(self) -> np.ndarray:
        """Initial state ``(n,)`` (a copy)."""
        return self._x0.copy()

    @np.errstate(over="ignore", invalid="ignore")  # overflow shows as inf/NaN in the result
    def initial_output(self) -> np.ndarray:
        """Output at ``t_0`` with zero input, ``C x0`` ``(p,)``."""
        return np.asarray(self.C @ self._x0)

    @np.errstate(over="ignore", invalid="ignore")  # overflow shows as inf/NaN in the result
    def simulate(self, u: np.ndarray) -> np.ndarray:
        """One trial: O(N n^2) time, O(N n) memory (recursive); O(N^2 p m) (lifted).

        Args:
            u: input ``(N, m)`` (``(N,)`` when m = 1).

        Returns:
            Output ``(N, p)``; inf/NaN where it overflows (an unstable plant), without a
            warning.
        """
        uu = v.trajectory("u", u, self._n, self.n_inputs)
        lifted = self._lifted_simulation() if self.simulates_lifted else None
        if lifted is None:
            return self._recursive(uu)
        g, y_free = lifted
        return np.asarray((g @ uu.reshape(-1)).reshape(self._n, self.n_outputs) + y_free)

    def _recursive(self, uu: np.ndarray) -> np.ndarray:
        return np.asarray(self.states(uu) @ self.C.T + uu @ self.D.T)

    def _lifted_simulation(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(G, y_free)``, formed on the first call; None when ``"auto"`` finds them not finite
        (the recursion then runs, and reports the overflow as a non-finite output)."""
        if self._lifted_sim is None:
            with np.errstate(over="ignore", invalid="ignore"):
                g = self.lifted()
                y_free = self._recursive(np.zeros((self._n, self.n_inputs)))
            if not (np.all(np.isfinite(g)) and np.all(np.isfinite(y_free))):
                if self.simulation == "auto":
                    self._lifted_unusable = True
                    return None
                raise NonFiniteError(
                    f"simulation: expected a finite lifted matrix G and free response for "
                    f"simulation='lifted', got NaN/inf for {self!r} (unstable A_d over N = "
                    f"{self._n} samples); use simulation='recursive'",
                    "simulation",
                )
            self._lifted_sim = (g, y_free)
        return self._lifted_sim

    @np.errstate(over="ignore", invalid="ignore")  # overflow shows as inf/NaN in the result
    def states(self, u: np.ndarray) -> np.ndarray:
        """State trajectory ``(N, n)`` at the samples ``t_0 .. t_{N-1}`` for input ``(N, m)``."""
        uu = v.trajectory("u", u, self._n, self.n_inputs)
        bu = uu @ self.Bd.T
        x = np.empty((self._n, self.n_states))
        xi = self._x0.copy()
        ad = self.Ad
        for j in range(self._n):
            x[j] = xi
            xi = ad @ xi + bu[j]
        return x

    def free_response(self) -> np.ndarray:
        """Output ``(N, p)`` for zero input (the response to ``x0``)."""
        return self._recursive(np.zeros((self._n, self.n_inputs)))

    # -- lifted description --------------------------------------------------------------------
    @np.errstate(over="ignore", invalid="ignore")  # overflow shows as inf/NaN in the result
    def markov_parameters(self, count: int | None = None) -> np.ndarray:
        """Markov parameters ``(count, p, m)``: ``D, C B_d, C A_d B_d, ...`` (count = N default)."""
        k = self._n if count is None else v.as_int("count", count, minimum=1)
        try:
            out = np.empty((k, self.n_outputs, self.n_inputs))
        except (MemoryError, ValueError) as exc:  # ValueError: beyond the largest array size
            raise ILCValueError(
                f"count: expected a count whose ({k}, {self.n_outputs}, {self.n_inputs}) array "
                f"fits in memory, got {v.short(count)}",
                "count",
            ) from exc
        out[0] = self.D
        ab = self.Bd.copy()
        for i in range(1, k):
            out[i] = self.C @ ab
            ab = self.Ad @ ab
        return out

    @property
    def relative_degree(self) -> tuple[int, ...]:
        """Per output, the first sample index at which some input changes it (N if never).

        Only ``D, C B_d, ..., C A_d^{n-1} B_d`` are needed: by Cayley-Hamilton an output whose
        first n + 1 Markov parameters vanish never responds.
        """
        mk = np.abs(self.markov_parameters(min(self._n, self.n_states + 1)))
        finite = np.isfinite(mk)
        scale = max(float(mk.max(where=finite, initial=0.0)), np.finfo(float).tiny)
        nz = (~finite | (mk > 1e-12 * scale)).any(axis=2)  # (N, p); an overflow is nonzero
        return tuple(
            int(np.argmax(nz[:, i])) if nz[:, i].any() else self._n for i in range(self.n_outputs)
        )

    def lifted(self) -> np.ndarray:
        """Lifted matrix ``G`` ``(N p, N m)``, ``y.ravel() = G u.ravel() + y_free.ravel()``.

        O(N^2 p m) memory (8 N^2 p m bytes: 2 GB at N = 8001, p = m = 2).
        """
        n, p, m = self._n, self.n_outputs, self.n_inputs
        mk = self.markov_parameters()
        j = np.arange(n)
        diff = j[:, None] - j[None, :]
        g = np.zeros((n, n, p, m))
        low = diff >= 0
        g[low] = mk[diff[low]]
        return g.transpose(0, 2, 1, 3).reshape(n * p, n * m)

    @np.errstate(over="ignore", invalid="ignore")  # overflow shows as inf/NaN in the result
    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """``P(z) = C (z I - A_d)^{-1} B_d + D`` at ``z = e^{j w}``, ``(len(w), p, m)``.

        Args:
            w: frequencies ``(k,)`` [rad/sample].

        Returns:
            ``(k, p, m)``; inf at a pole on the unit circle (e.g. ``w = 0`` for an integrator).
        """
        z = np.exp(1j * v.finite_array("w", w, ndim=1))
        lhs = z[:, None, None] * np.eye(self.n_states)[None] - self.Ad[None]
        rhs = np.broadcast_to(self.Bd.astype(complex), (z.size, *self.Bd.shape))
        try:
            sol = np.linalg.solve(lhs, rhs)
        except np.linalg.LinAlgError:  # a pole on the grid: solve frequency by frequency
            sol = np.empty(rhs.shape, complex)
            for i in range(z.size):
                try:
                    sol[i] = np.linalg.solve(lhs[i], rhs[i])
                except np.linalg.LinAlgError:
                    sol[i] = np.inf
        return np.asarray(self.C @ sol + self.D)

    def with_samples(self, N: int) -> LinearPlant:
        """The same discrete plant over a horizon of ``N`` samples."""
        return LinearPlant(
            self.Ad, self.Bd, self.C, self._dt, N, self._x0, True, self.D, self.simulation
        )

    def __repr__(self) -> str:
        return (
            f"LinearPlant(n={self.n_states}, m={self.n_inputs}, p={self.n_outputs}, "
            f"dt={self._dt}, N={self._n}"
            + ("" if self.simulation == "recursive" else f", simulation={self.simulation!r}")
            + ")"
        )
