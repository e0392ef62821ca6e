r"""How much memory an experiment needs, estimated before it runs, and the budget it must fit.

An ILC run keeps every trial (:func:`ilc.run` records ``u``, ``y`` and ``e``, ``(N, nv)`` each),
the plant rolls out ``(N + 1, nv)`` trajectories, and the model-based law linearises the model
arm along each trial into ``(N, 2 nv, 2 nv)`` matrices. All of it grows with the samples per
trial ``N = horizon / dt``, so a tiny ``dt`` or a huge horizon asks for more memory than the
machine has: :func:`run_bytes` estimates it from ``N``, ``nv``, the trials and the law, so the
run can be refused with the estimate instead of dying in a ``MemoryError`` minutes later.

.. math::

    \text{bytes} \approx N \big(n_v (200 + 64 K) + c_\text{law}\, n_v^2\big)
        + [\text{lifted}]\; 40\,(N n_v)^2,

with ``K`` the trials, :math:`c_\text{law}` 400 B for ``model-based`` (the LTV model, its RK4
discretisation and the Riccati step), 320 B for ``norm-optimal`` (its Riccati gains) and 0 for
p/d/pd, and the lifted term for ``norm-optimal`` where :class:`ilc.NormOptimal` factors the
lifted ``G`` (``N nv <= 2000``). The coefficients bound what was measured (peak of
``tracemalloc`` and of the resident set, the paper arm and a UR5, N from 1000 to 200000) by
a margin of 1.1 to 2; the interpreter and the libraries take some 0.3 GiB more, not counted.
A sweep keeps every finished run too (:func:`sweep_record_bytes`), and each of its worker
processes takes :data:`WORKER_BYTES` of its own.

The budget (:func:`memory_budget`) is half the machine's memory (the smaller of the physical
memory and the cgroup limit) unless the environment variable ``TWOLINK_ILC_MEMORY_BUDGET``
sets it: bytes, or a number with ``K``, ``M``, ``G`` or ``T`` (powers of 1024), e.g. ``8G``.
Those rules live in :mod:`ilc.memory` (which :func:`ilc.run` checks against too); this module
raises them as :class:`~twolink_pin.exceptions.InputError`.
"""

from __future__ import annotations

from ilc import memory as _ilc_memory
from ilc.exceptions import ILCValueError
from ilc.memory import BUDGET_ENV, BUDGET_FRACTION, format_size, machine_memory
from twolink_pin.exceptions import InputError

__all__ = [
    "BUDGET_ENV",
    "BUDGET_FRACTION",
    "WORKER_BYTES",
    "format_size",
    "machine_memory",
    "memory_budget",
    "parse_size",
    "run_bytes",
    "sweep_record_bytes",
]

#: per sample and joint: rollout buffers, reference, working arrays [bytes]
BASE_BYTES = 200
#: per sample, joint and trial: ``u``, ``y``, ``e`` recorded, copied once at the end [bytes]
TRIAL_BYTES = 64
#: per sample and nv^2, by law: the model-based LTV model, the norm-optimal Riccati gains [bytes]
LAW_BYTES = {"model-based": 400, "norm-optimal": 320}
#: private memory of one pool worker before it runs anything [bytes] (measured: 75 MiB forked,
#: the interpreter, NumPy, Pinocchio and the compiled kernels loaded)
WORKER_BYTES = 128 * 2**20
#: ``ilc.NormOptimal`` factors the lifted ``G`` when ``N nv`` is at most this ...
LIFTED_MAX = 2000
#: ... with about this many bytes per entry of ``G`` (G, G^T Q, the normal matrix, its factor)
LIFTED_BYTES = 40


def run_bytes(n_samples: float, nv: int, trials: int, law: str) -> float:
    """Estimated peak memory of one ILC run [bytes] (see the module docstring).

    Args:
        n_samples: samples per trial ``N`` (a float, so an absurd ``horizon / dt`` stays finite
            or ``inf`` instead of overflowing).
        nv: joints of the arm.
        trials: maximum trials (all assumed recorded).
        law: the law's name (``"p"``, ``"d"``, ``"pd"``, ``"norm-optimal"``, ``"model-based"``).
    """
    n = float(n_samples)
    per_sample = nv * (BASE_BYTES + TRIAL_BYTES * float(trials)) + LAW_BYTES.get(law, 0) * nv**2
    total = n * per_sample
    if law == "norm-optimal" and n * nv <= LIFTED_MAX:
        total += LIFTED_BYTES * (n * nv) ** 2
    return total


def sweep_record_bytes(runs: float, trials: int, keys: int) -> float:
    """Estimated memory a sweep's process keeps for ``runs`` finished runs [bytes].

    Each run is an :class:`~twolink_pin.experiments.sweeps.Outcome` (two lists of ``trials``
    floats, the drawn ``keys`` parameters), held three times at the end (the outcomes, their
    ``sweep.json`` dictionary and its indented text): about ``5000 + 350 trials + 300 keys``
    bytes (measured with ``tracemalloc``: 4.9 KB at 2 trials and 1 key, 7.9 KB at 10 and 3,
    21 KB at 50 and 6).
    """
    return float(runs) * (5000.0 + 350.0 * float(trials) + 300.0 * float(keys))


def parse_size(text: str, name: str = BUDGET_ENV) -> int:
    """``"8G"`` -> ``8 * 2**30`` (:func:`ilc.memory.parse_size`, the same rules).

    Raises:
        InputError: not such a size, or not > 0 (named ``name``).
    """
    try:
        return _ilc_memory.parse_size(text, name)
    except ILCValueError as exc:
        raise InputError(str(exc), name) from None


def memory_budget() -> tuple[int, str]:
    """``(budget [bytes], where it comes from)``, e.g. ``(13_500_000_000, "half of this
    machine's 25.2 GiB")``.

    Raises:
        InputError: :data:`BUDGET_ENV` is set to something that is not a size.
    """
    try:
        return _ilc_memory.memory_budget()
    except ILCValueError as exc:
        raise InputError(str(exc), BUDGET_ENV) from None
