"""An arm's visual model: :class:`VisualGeometry`, a ``pin.GeometryModel`` built once, on demand.

The dynamics never depend on it: the visual and collision elements are checked in Python first
(:func:`twolink_pin.model.urdf_check.visual_problem`), and a URDF whose visuals cannot be loaded
(a malformed shape, a missing mesh) gives ``None`` with a warning instead of an error.
"""

from __future__ import annotations

import warnings
from typing import Any

from twolink_pin.exceptions import VisualGeometryWarning
from twolink_pin.model.urdf_check import visual_problem
from twolink_pin.model.urdf_prepare import prepare_urdf


class VisualGeometry:
    """Builds an arm's visual ``pin.GeometryModel`` from its URDF on first use, once.

    Meshes are looked up in the given package directories and in ``example-robot-data``'s.
    If they cannot be loaded the result is ``None`` and :attr:`error` says why (a warning is
    issued too), so that dynamics never depend on meshes being present.

    Args:
        text: the URDF text that Pinocchio parsed.
        package_dirs: directories resolving ``package://`` URIs and relative mesh paths.
        full_model: the model before locking joints.
        locked_ids: joint indices of ``full_model`` that were locked (may be empty).
        q_ref: configuration of ``full_model`` at which they were locked [rad or m].
    """

    def __init__(
        self,
        text: str,
        package_dirs: list[str],
        full_model: Any,
        locked_ids: list[int],
        q_ref: Any,
    ) -> None:
        self.text = text
        self.package_dirs = package_dirs
        self.full_model = full_model
        self.locked_ids = locked_ids
        self.q_ref = q_ref
        self.error: str | None = None
        self._built = False
        self._geom: Any = None

    def visual(self) -> Any:
        """The visual geometry model (built on the first call, then cached), or ``None``."""
        if not self._built:
            self._built = True
            self._geom = self._build()
        return self._geom

    def fresh(self) -> VisualGeometry:
        """A new, unbuilt loader from the same source (for an independent copy of an arm)."""
        return VisualGeometry(
            self.text, self.package_dirs, self.full_model, self.locked_ids, self.q_ref
        )

    def _build(self) -> Any:
        import pinocchio as pin

        from twolink_pin.model.example_robots import package_dirs

        dirs = [*self.package_dirs, *package_dirs()]
        locked = [self.full_model.names[i] for i in self.locked_ids]
        text = prepare_urdf(self.text, locked, keep_visuals=True)
        problem = visual_problem(text)
        if problem is not None:
            self.error = f"visual geometry not loaded: {problem}"
            warnings.warn(self.error, VisualGeometryWarning, stacklevel=3)
            return None
        try:
            geom = pin.buildGeomFromUrdfString(
                self.full_model, text, pin.GeometryType.VISUAL, package_dirs=dirs
            )
            if self.locked_ids:
                _, geom = pin.buildReducedModel(self.full_model, geom, self.locked_ids, self.q_ref)
        except Exception as exc:  # the C++ loaders raise ValueError, RuntimeError, ...
            self.error = f"visual geometry not loaded: {exc} (package_dirs: {dirs})"
            warnings.warn(self.error, VisualGeometryWarning, stacklevel=3)
            return None
        return geom
