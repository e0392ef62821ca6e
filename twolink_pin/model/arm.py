r"""The public arm model: a fixed-base tree of revolute and prismatic joints on Pinocchio.

.. math::

    M(q)\ddot q + C(q, \dot q) + G(q) = \tau - D \dot q

``M``, ``C`` and ``G`` come from Pinocchio's algorithms (CRBA, Coriolis matrix, generalised
gravity), forward dynamics from ABA, and the linearisation from the analytic ABA derivatives.
``D = diag(damping)`` is the joint viscous damping: Pinocchio parses it from the URDF but its
ABA ignores it, so :class:`Arm` applies it in :meth:`Arm.forward_dynamics` and
:meth:`Arm.linearize` alike.

Arrays in and out are 1-D of shape ``(nv,)``; bad shapes or NaN/inf raise
:class:`~twolink_pin.exceptions.InputError` naming the argument.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from twolink_pin._validation import FloatArray, as_vector, check_finite
from twolink_pin.exceptions import FrameNotFound, InputError, ModelError
from twolink_pin.model import arm_edits
from twolink_pin.model.arm_params import params_urdf
from twolink_pin.model.closed_form import Params
from twolink_pin.model.dynamic_parameters import dynamic_parameters
from twolink_pin.model.parameter_diff import ParameterChange, parameter_diff
from twolink_pin.model.resources import bundled_urdf_path
from twolink_pin.model.urdf_load import LockedJoints, build_model, read_urdf_source
from twolink_pin.model.visuals import VisualGeometry
from twolink_pin.paper import constants as _paper

if TYPE_CHECKING:  # pragma: no cover
    import control

_F64 = np.dtype(np.float64)


@dataclass(frozen=True)
class _Source:
    """Where a model came from, kept for ``copy()`` and the lazy visual model."""

    text: str
    path: Path | None
    params: Params | None


class Arm:
    """A fixed-base arm of revolute (and prismatic) joints on Pinocchio.

    Build it with :meth:`paper`, :meth:`from_params` or :meth:`from_urdf`; change it with its
    edits (``with_payload``, ``with_link``, ..., :mod:`~twolink_pin.model.arm_edits`), each a
    new arm.

    Attributes:
        model: the ``pin.Model`` (gravity set to ``[0, 0, -g]``; ``model.damping`` holds D).
        data: a ``pin.Data`` of ``model``, used by every method (not thread-safe).
    """

    def __init__(
        self,
        model: pin.Model,
        source: _Source,
        geometry: VisualGeometry,
        damping: FloatArray,
        data: pin.Data | None = None,
    ) -> None:
        self.model = model
        self.data = model.createData() if data is None else data
        self._source = source
        self._geometry = geometry
        self._nv = int(model.nv)
        self._shape = (self._nv,)
        self._damping = np.array(damping, dtype=float)
        self._has_damping = bool(np.any(self._damping != 0.0))
        self.model.damping = self._damping.copy()
        self._a_template = np.zeros((2 * self._nv, 2 * self._nv))
        self._a_template[: self._nv, self._nv :] = np.eye(self._nv)

    # ---------------------------------------------------------------- constructors
    @classmethod
    def paper(cls) -> Arm:
        """The paper's arm: the bundled ``urdf/two_link.urdf`` with ``g = 9.8`` [m/s^2]."""
        arm = cls.from_urdf(bundled_urdf_path(), g=_paper.G)
        arm._source = replace(arm._source, params=Params(**_paper.params()))
        return arm

    @classmethod
    def from_params(
        cls,
        m1: float = _paper.M1,
        m2: float = _paper.M2,
        l1: float = _paper.L1,
        l2: float = _paper.L2,
        g: float = _paper.G,
        payload: float = 0.0,
        damping: Sequence[float] = (0.0, 0.0),
    ) -> Arm:
        """The paper's arm with other parameters, from the bundled file's template.

        Args:
            m1: mass of link 1 [kg], > 0.
            m2: mass of link 2 [kg], > 0.
            l1: length of link 1 [m], in ``(0, 1e4]``.
            l2: length of link 2 [m], in ``(0, 1e4]``.
            g: gravity [m/s^2], in ``[0, 1e6]``.
            payload: point mass at the tip of link 2 [kg], >= 0.
            damping: viscous damping of joints 1 and 2 [N m s/rad], each in ``[0, 1e9]``.

        Raises:
            ModelError: a parameter that is not finite or out of range, named with its value;
                or parameters so far apart in scale that the mass matrix is ill-conditioned
                (condition number above 1e12, e.g. ``m1=1e15``).
        """
        text, params = params_urdf(m1, m2, l1, l2, g, payload, damping)
        arm = cls.from_urdf(text, g=params.g)
        arm._source = replace(arm._source, params=params)
        return arm

    @classmethod
    def from_urdf(
        cls,
        source: str | bytes | PathLike[str],
        g: float = _paper.G,
        *,
        damping: ArrayLike | None = None,
        locked_joints: LockedJoints = None,
        package_dirs: Sequence[str | PathLike[str]] | str | PathLike[str] | None = (),
    ) -> Arm:
        """Any fixed-base URDF of revolute, continuous or prismatic joints.

        The URDF is validated before Pinocchio parses it (:mod:`twolink_pin.model.urdf_check`);
        continuous joints load as revolute joints with wide limits, so ``nq == nv``; a prismatic
        joint's position is in m and its force in N (its damping in N s/m). Sizes and
        values are bounded (:mod:`twolink_pin.model.model_bounds`: at most 100 movable joints,
        origins within 1e4 m, ``g`` up to 1e6 m/s^2, damping up to 1e9 N m s/rad).

        Args:
            source: a file path, the URDF's XML as a string, or the file's bytes (decoded as
                their XML declaration or byte-order mark says: :mod:`twolink_pin.model.
                urdf_source`).
            g: gravity [m/s^2] along ``-z``, in ``[0, 1e6]``.
            damping: joint viscous damping [N m s/rad], shape ``(nv,)``, each in ``[0, 1e9]``;
                default: the URDF's ``<dynamics damping=...>`` values.
            locked_joints: joints to lock (remove), e.g. a gripper's prismatic fingers: a list
                of names (locked at 0, or the nearest limit; a single string is one name) or a
                ``{name: position}`` mapping.
            package_dirs: extra directories to resolve ``package://`` mesh URIs (one path, a
                sequence of paths, or ``None`` for none).

        Raises:
            ModelError: ``source`` is empty, a directory, a missing or unreadable file, or a
                string that is neither a path nor XML; the URDF is not well-formed XML or not
                a valid fixed-base tree of revolute and prismatic joints within the bounds (see
                :func:`twolink_pin.model.urdf_check.check_urdf`); its mass matrix is singular
                or ill-conditioned at the neutral configuration, or its dynamics overflow
                there; or ``g``, ``damping`` (NaN included) or ``locked_joints`` are invalid.

        Warns:
            ModelWarning: joint friction, which the model ignores; a link with zero mass but
                a non-zero inertia.
        """
        text, path = read_urdf_source(source)
        built = build_model(text, g, locked_joints, damping)
        if package_dirs is None:  # as "no extra directories"
            package_dirs = ()
        if isinstance(package_dirs, (str, PathLike)):
            package_dirs = (package_dirs,)
        if not all(isinstance(p, (str, PathLike)) for p in package_dirs):
            raise InputError(
                f"package_dirs: expected directory paths, got {package_dirs!r}", "package_dirs"
            )
        dirs = [str(p) for p in package_dirs]
        if path is not None:
            dirs += [str(parent) for parent in list(path.parents)[:4]]
        geometry = VisualGeometry(text, dirs, built.full_model, built.locked_ids, built.q_ref)
        return cls(built.model, _Source(text, path, None), geometry, built.damping, built.data)

    def copy(self) -> Arm:
        """An independent arm: its own ``pin.Model`` and ``pin.Data``."""
        return type(self)(
            pin.Model(self.model), self._source, self._geometry.fresh(), self._damping
        )

    def rebuilt(
        self, urdf_text: str, *, damping: FloatArray | None = None,
        armature: FloatArray | None = None,
    ) -> Arm:  # fmt: skip
        """A new arm from ``urdf_text`` (an edit of :attr:`urdf_text`) with this arm's gravity,
        locked joints (at the positions they were locked at), package directories and, unless
        given, damping [N m s/rad] and armature [kg m^2] (each ``(nv,)``)."""
        geometry = self._geometry
        full = geometry.full_model
        locked = {
            str(full.names[i]): float(geometry.q_ref[full.joints[i].idx_q])
            for i in geometry.locked_ids
        }
        new = type(self).from_urdf(
            urdf_text, g=self.gravity_constant,
            damping=self.damping if damping is None else damping,
            locked_joints=locked or None, package_dirs=geometry.package_dirs,
        )  # fmt: skip
        new.model.armature[:] = self.armature if armature is None else armature
        return new

    # ---------------------------------------------------------------- properties
    @property
    def nq(self) -> int:
        """Size of the configuration ``q`` (equal to :attr:`nv`)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of joints (size of ``v`` and ``tau``)."""
        return self._nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the movable joints, in the order of ``q``."""
        return list(self.model.names)[1:]

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model (links, joints, fixed frames)."""
        return [frame.name for frame in self.model.frames]

    @property
    def damping(self) -> FloatArray:
        """Joint viscous damping coefficients ``D`` [N m s/rad], shape ``(nv,)`` (a copy)."""
        return self._damping.copy()

    @property
    def gravity_constant(self) -> float:
        """Gravity ``g`` [m/s^2], acting along ``-z``."""
        return float(-self.model.gravity.linear[2])

    @property
    def params(self) -> Params | None:
        """The :meth:`from_params` / :meth:`paper` parameters; ``None`` for a generic URDF."""
        return self._source.params

    @property
    def urdf_text(self) -> str:
        """The URDF text the arm was built from: as given, or as edited by ``with_*``."""
        return self._source.text

    @property
    def urdf_path(self) -> Path | None:
        """The URDF file's path, or ``None`` when built from a string."""
        return self._source.path

    @property
    def visual_model(self) -> pin.GeometryModel | None:
        """The visual ``pin.GeometryModel`` (built on first use), or ``None`` if meshes could
        not be loaded; :attr:`visual_model_error` then says why."""
        return self._geometry.visual()

    @property
    def visual_model_error(self) -> str | None:
        """Why :attr:`visual_model` is ``None``; ``None`` when it loaded (or is not built yet)."""
        return self._geometry.error

    def __repr__(self) -> str:
        name = self.model.name or "arm"
        return f"Arm({name!r}, nv={self._nv}, g={self.gravity_constant:g})"

    # ---------------------------------------------------------------- input checks
    def _vec(self, name: str, x: ArrayLike) -> FloatArray:
        """Fast path for float64 arrays of the right shape; finiteness is checked after."""
        if type(x) is np.ndarray and x.shape == self._shape and x.dtype is _F64:
            return x
        return as_vector(name, x, self._nv)

    @staticmethod
    def _check_finite3(q: FloatArray, v: FloatArray, tau: FloatArray) -> None:
        """Raise InputError naming the first of q, v, tau that holds NaN or inf.

        One Python sum over the three (cheap for small arrays) is finite iff all are; a
        non-finite sum (NaN, inf, or an overflow of huge values) falls back to exact checks.
        """
        if not math.isfinite(sum(q.tolist()) + sum(v.tolist()) + sum(tau.tolist())):
            check_finite("q", q)
            check_finite("v", v)
            check_finite("tau", tau)

    # ---------------------------------------------------------------- dynamics
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space inertia matrix ``M(q)`` [kg m^2], shape ``(nv, nv)``, symmetric."""
        q = as_vector("q", q, self._nv)
        upper = pin.crba(self.model, self.data, q)
        return np.triu(upper) + np.triu(upper, 1).T

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        r"""Coriolis matrix ``C(q, v)`` [kg m^2/s], shape ``(nv, nv)``: the factorisation with
        :math:`\dot M - 2C` skew-symmetric."""
        q = as_vector("q", q, self._nv)
        v = as_vector("v", v, self._nv)
        return np.array(pin.computeCoriolisMatrix(self.model, self.data, q, v))

    def coriolis(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Coriolis and centrifugal torques ``C(q, v) v`` [N m], shape ``(nv,)`` (eq. 3's C)."""
        return self.coriolis_matrix(q, v) @ as_vector("v", v, self._nv)

    def gravity(self, q: ArrayLike) -> FloatArray:
        """Gravity torques ``G(q)`` [N m], shape ``(nv,)``: the holding torque at rest."""
        q = as_vector("q", q, self._nv)
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        r"""Joint accelerations [rad/s^2], shape ``(nv,)``.

        .. math:: \ddot q = M^{-1} (\tau - D \dot q - C(q, \dot q) - G(q))

        Args:
            q: joint angles [rad], shape ``(nv,)``.
            v: joint velocities [rad/s], shape ``(nv,)``.
            tau: joint torques [N m], shape ``(nv,)``.
        """
        q = self._vec("q", q)
        v = self._vec("v", v)
        tau = self._vec("tau", tau)
        self._check_finite3(q, v, tau)
        tau_eff = tau - self._damping * v if self._has_damping else tau
        return pin.aba(self.model, self.data, q, v, tau_eff)

    def linearize(
        self, q: ArrayLike, v: ArrayLike | None = None, tau: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        r"""Analytic linearisation of the forward dynamics at ``(q, v, tau)``.

        State ``x = [q, v]``, input ``u = tau``:

        .. math::

            A = \begin{bmatrix} 0 & I \\ \partial\ddot q/\partial q &
                \partial\ddot q/\partial v - M^{-1} D \end{bmatrix}, \quad
            B = \begin{bmatrix} 0 \\ M^{-1} \end{bmatrix}

        from ``pin.computeABADerivatives`` (no finite differences).

        Args:
            q: joint angles [rad], shape ``(nv,)``.
            v: joint velocities [rad/s]; default zero.
            tau: joint torques [N m]; default the holding torque ``gravity(q)``.

        Returns:
            ``(A, B)`` of shapes ``(2 nv, 2 nv)`` and ``(2 nv, nv)``.
        """
        n = self._nv
        q = self._vec("q", q)
        v = np.zeros(n) if v is None else self._vec("v", v)
        tau = self.gravity(q) if tau is None else self._vec("tau", tau)
        self._check_finite3(q, v, tau)
        tau_eff = tau - self._damping * v if self._has_damping else tau
        ddq_dq, ddq_dv, minv = pin.computeABADerivatives(self.model, self.data, q, v, tau_eff)
        a_mat = self._a_template.copy()
        a_mat[n:, :n] = ddq_dq
        a_mat[n:, n:] = ddq_dv
        if self._has_damping:
            a_mat[n:, n:] -= minv * self._damping
        b_mat = np.zeros((2 * n, n))
        b_mat[n:] = minv
        return a_mat, b_mat

    def state_space(
        self, q: ArrayLike, v: ArrayLike | None = None, tau: ArrayLike | None = None
    ) -> control.StateSpace:
        """:meth:`linearize` as a python-control ``StateSpace`` with ``C = [I 0]``, ``D = 0``.

        States are named ``q_<joint>`` and ``v_<joint>``, inputs ``tau_<joint>``, outputs
        ``q_<joint>``.
        """
        import control

        a_mat, b_mat = self.linearize(q, v, tau)
        n = self._nv
        c_mat = np.hstack([np.eye(n), np.zeros((n, n))])
        names = self.joint_names
        return control.ss(
            a_mat,
            b_mat,
            c_mat,
            np.zeros((n, n)),
            states=[f"q_{j}" for j in names] + [f"v_{j}" for j in names],
            inputs=[f"tau_{j}" for j in names],
            outputs=[f"q_{j}" for j in names],
        )

    # ---------------------------------------------------------------- kinematics
    def frame_id(self, frame: str) -> int:
        """Index of a frame by name.

        Raises:
            FrameNotFound: no such frame; the message lists the valid ones.
        """
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise FrameNotFound(str(frame), self.frame_names)
        return int(self.model.getFrameId(frame))

    def frame_position(self, q: ArrayLike, frame: str) -> FloatArray:
        """World position [m] of a frame's origin at configuration ``q``, shape ``(3,)``."""
        fid = self.frame_id(frame)
        q = as_vector("q", q, self._nv)
        pin.forwardKinematics(self.model, self.data, q)
        return np.array(pin.updateFramePlacement(self.model, self.data, fid).translation)

    # ---------------------------------------------------------------- edits (new arms)
    @property
    def armature(self) -> FloatArray:
        """Rotor inertia reflected to each joint [kg m^2], shape ``(nv,)`` (a copy):
        ``model.armature``, added to the diagonal of ``M``."""
        return np.array(self.model.armature, dtype=float)

    def with_payload(
        self, mass: float, frame: str, offset: ArrayLike = (0.0, 0.0, 0.0),
        inertia: ArrayLike | None = None,
    ) -> Arm:  # fmt: skip
        """A new arm carrying a rigid payload fixed to ``frame``.

        In the URDF: a new link ``payload`` (``payload_2``, ... if taken) with the payload's
        ``<inertial>`` and a sphere ``<visual>`` sized from the mass (shown in the replay), fixed
        to the frame's link at ``offset`` by a joint ``payload_joint``. Pinocchio merges it into
        the body of the joint that moves the frame.

        Args:
            mass: payload mass [kg], >= 0.
            frame: a link, or a joint (its child link's frame), e.g. UR5's ``"tool0"`` or
                Panda's ``"panda_hand_tcp"``.
            offset: the payload's centre of mass in ``frame``'s axes [m], shape ``(3,)``.
            inertia: rotational inertia about the centre of mass in ``frame``'s axes
                [kg m^2]: a 3x3 matrix, ``[ixx, ixy, ixz, iyy, iyz, izz]`` or the principal
                moments ``[ixx, iyy, izz]``; default zero (a point mass).

        Raises:
            FrameNotFound: ``frame`` is no link or joint (the message lists the valid frames).
            ModelError: mass negative or not finite; offset or inertia not finite or of
                another shape; an inertia that is not physical (see :meth:`with_link`).
        """
        return arm_edits.with_payload(self, mass, frame, offset, inertia)

    def with_link(
        self, link: str, *, mass: float | None = None, com: ArrayLike | None = None,
        inertia: ArrayLike | None = None, scale: float | None = None,
    ) -> Arm:  # fmt: skip
        """A new arm with one link's inertial parameters set or scaled.

        Parameters not given are kept. ``scale`` multiplies the mass and the inertia and keeps
        the centre of mass (it may be combined with ``com``, not with ``mass`` or ``inertia``).

        Args:
            link: a link of the URDF (see :attr:`urdf_text`).
            mass: the link's mass [kg], >= 0.
            com: its centre of mass in the link frame [m], shape ``(3,)``.
            inertia: its rotational inertia about the centre of mass in the link frame's axes
                [kg m^2]: a 3x3 matrix, ``[ixx, ixy, ixz, iyy, iyz, izz]`` or the principal
                moments ``[ixx, iyy, izz]``.
            scale: factor >= 0 on the mass and the inertia.

        Raises:
            ModelError: an unknown link (the message lists the valid ones); nothing to change,
                or ``scale`` with ``mass``/``inertia``; a negative or non-finite mass or scale;
                an inertia that is not symmetric, not positive semi-definite or breaks the
                triangle inequality; or an arm whose mass matrix becomes singular.
        """
        return arm_edits.with_link(self, link, mass=mass, com=com, inertia=inertia, scale=scale)

    def with_damping(self, values: ArrayLike | Mapping[str, float]) -> Arm:
        """A new arm with joint viscous damping ``values`` [N m s/rad], a scalar for every joint,
        shape ``(nv,)``, or ``{joint: value}`` (the other joints keep theirs), >= 0 (written
        into the URDF's ``<dynamics damping=...>`` too).

        Raises:
            ModelError: wrong shape, non-finite or negative values (naming the joints).
        """
        return arm_edits.with_damping(self, values)

    def with_armature(self, values: ArrayLike | Mapping[str, float]) -> Arm:
        """A new arm with rotor inertia ``values`` [kg m^2], a scalar for every joint, shape
        ``(nv,)`` or ``{joint: value}`` (the other joints keep theirs), >= 0
        (``model.armature``: ``M(q) + diag(values)``; not part of the URDF text).

        Raises:
            ModelError: wrong shape, non-finite or negative values (naming the joints).
        """
        return arm_edits.with_armature(self, values)

    def dynamic_parameters(self) -> FloatArray:
        """The bodies' inertial parameters, shape ``(nv, 10)``, one row per joint in the order
        of ``q``, in Pinocchio's order ``[m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``
        ([kg], [kg m], [kg m^2]; about the joint frame's origin): each body with every link
        fixed to it merged in (see :mod:`twolink_pin.model.dynamic_parameters`)."""
        return dynamic_parameters(self.model)

    def with_dynamic_parameters(self, pi: ArrayLike) -> Arm:
        """A new arm whose bodies have the parameters ``pi`` (shape ``(nv, 10)``, as from
        :meth:`dynamic_parameters`).

        Each body's main link (its joint's child link) takes ``pi`` minus what the links fixed
        to it contribute; those links keep their inertials.

        Raises:
            ModelError: ``pi`` of the wrong shape or not finite; a body, or the main link that
                takes the difference, that is not physical (named with its joint and link).
        """
        return arm_edits.with_dynamic_parameters(self, pi)

    def parameter_diff(self, other: Arm) -> list[ParameterChange]:
        """The parameters in which this arm differs from ``other``: links' mass, com and
        inertia, payloads, damping, armature, gravity (see
        :func:`twolink_pin.model.parameter_diff.parameter_diff`); empty if none.

        Raises:
            ModelError: ``other`` is not an arm.
        """
        if not isinstance(other, Arm):
            raise ModelError(f"other: expected an Arm, got {type(other).__name__}", "other")
        return parameter_diff(self, other)
