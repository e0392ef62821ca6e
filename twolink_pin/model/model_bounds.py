"""The documented bounds of an arm model, URDF numbers read against them, and long values cut.

A URDF (or a parameter) past one of these bounds is refused with a
:class:`~twolink_pin.exceptions.ModelError` naming the element or argument, the value and the
bound, before Pinocchio sees it. The bounds are far beyond any real arm; they exist so that the
model's working memory stays small and its dynamics stay finite.

- :data:`MAX_JOINTS` movable joints (degrees of freedom after locking). A ``pin.Data``'s second
  order derivative tensors grow as :math:`n_v^3`: about 70 MB at 100 joints, 4 GB at 400.
- :data:`MAX_LINKS` links and as many joints in one URDF; :data:`MAX_XML_DEPTH` levels of
  nested XML elements (a URDF needs about 6); :data:`MAX_NAME` characters in a name.
- :data:`MAX_OFFSET` [m] for each coordinate of a joint's or an inertial's ``<origin xyz>``
  (a chain of :data:`MAX_JOINTS` such offsets stays far from overflow in ``m d^2``).
- :data:`MAX_GRAVITY` [m/s^2] for ``g`` and :data:`MAX_DAMPING` [N m s/rad] for a joint's viscous
  damping: with them ``forward_dynamics`` stays finite for finite, moderate inputs.

Masses and inertias are only required finite (``m = 1e300`` with a well-conditioned mass matrix
is fine); whatever still overflows is caught after parsing by
:func:`twolink_pin.model.urdf_load.build_model`, which checks that ``M``, ``M^{-1}``, gravity
and the forward dynamics are finite at the neutral configuration.

:func:`floats` reads a URDF attribute as finite numbers and :func:`check_origin` an ``<origin>``
within :data:`MAX_OFFSET`, for the checks of :mod:`twolink_pin.model.urdf_check` and
:mod:`twolink_pin.model.urdf_joint_check`. Error messages quote URDF values with :func:`shown`,
which cuts them to :data:`SHOWN_CHARS`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable

from twolink_pin.exceptions import ModelError

#: Most movable (not locked, not fixed) joints in one arm.
MAX_JOINTS = 100
#: Most ``<link>`` elements, and most ``<joint>`` elements, in one URDF.
MAX_LINKS = 1000
#: Deepest nesting of XML elements (``<robot>`` is level 1).
MAX_XML_DEPTH = 100
#: Most XML elements in one URDF, and most attributes on one element (counted while the text
#: is scanned, before the tree is built: 100,000 attributes on one link took 78 s to load).
MAX_XML_ELEMENTS, MAX_XML_ATTRIBUTES = 200_000, 100
#: Most ``<visual>`` and ``<collision>`` elements whose geometry is built for the viewer
#: (2,000 took 10 s, 20,000 over 300 s): more gets no visual model and a warning.
MAX_VISUALS = 500
#: Longest link or joint name [characters].
MAX_NAME = 256
#: Largest magnitude of an ``<origin xyz>`` coordinate of a joint or an inertial [m].
MAX_OFFSET = 1.0e4
#: Largest gravity ``g`` [m/s^2].
MAX_GRAVITY = 1.0e6
#: Largest joint viscous damping [N m s/rad].
MAX_DAMPING = 1.0e9
#: Characters of a value quoted in an error message before it is cut.
SHOWN_CHARS = 60


def shown(value: object, limit: int = SHOWN_CHARS) -> str:
    """``repr(value)``, cut to about ``limit`` characters with the full length said.

    >>> shown("9" * 10, limit=8)
    "'999...' (10 characters)"
    """
    text = repr(value)
    if len(text) <= limit:
        return text
    size = f" ({len(value)} characters)" if isinstance(value, str) else ""
    return f"{text[: max(limit - 4, 1)]}...{text[0] if isinstance(value, str) else ''}{size}"


def shown_list(names: Iterable[object], limit: int = 8) -> str:
    """``'a', 'b', ... (N more)``: at most ``limit`` items, each :func:`shown`."""
    items = list(names)
    text = ", ".join(shown(n) for n in items[:limit])
    return text + (f", ... ({len(items) - limit} more)" if len(items) > limit else "")


def at_most(name: str, value: float, high: float, unit: str, element: str | None = None) -> None:
    """Raise :class:`ModelError` if ``|value| > high``.

    Args:
        name: what the value is (an argument, or e.g. ``"joint 'j1' origin xyz"``).
        value: the value.
        high: the bound (see the module's constants).
        unit: the unit, e.g. ``"m"``.
        element: the link or joint named by the error, if any; else ``name`` is the argument.

    Raises:
        ModelError: e.g. ``g: expected a value <= 1e+06 [m/s^2], got 1e+308``.
    """
    if abs(value) > high:
        raise ModelError(
            f"{name}: expected a value <= {high:g} [{unit}] in magnitude, got {value:g} (far "
            "beyond any arm; see twolink_pin.model.model_bounds)",
            element,
            argument=name if element is None else element,
        )


def floats(text: str | None, n: int, what: str, element: str, default: str) -> list[float]:
    """The ``n`` finite numbers of an attribute ``text`` (``default`` when it is missing).

    Raises:
        ModelError: ``{what}: expected n finite numbers, got '...'``, naming ``element``.
    """
    raw = default if text is None else text
    try:
        values = [float(s) for s in raw.split()]
    except ValueError:
        raise ModelError(f"{what}: expected {n} numbers, got {shown(raw)}", element) from None
    if len(values) != n or not all(math.isfinite(x) for x in values):
        raise ModelError(f"{what}: expected {n} finite numbers, got {shown(raw)}", element)
    return values


def check_origin(parent: ET.Element, what: str, element: str) -> list[float]:
    """The ``xyz`` of ``parent``'s ``<origin>`` [m], each within :data:`MAX_OFFSET`.

    Raises:
        ModelError: ``rpy`` or ``xyz`` not 3 finite numbers, or an ``xyz`` coordinate past
            :data:`MAX_OFFSET`.
    """
    origin = parent.find("origin")
    if origin is None:
        return [0.0, 0.0, 0.0]
    floats(origin.get("rpy"), 3, f"{what} origin rpy", element, "0 0 0")
    xyz = floats(origin.get("xyz"), 3, f"{what} origin xyz", element, "0 0 0")
    for x in xyz:
        at_most(f"{what} origin xyz", x, MAX_OFFSET, "m", element)
    return xyz


def count_problem(text: str) -> str | None:
    """Why URDF ``text`` has too many XML elements, or attributes on one element, or
    ``None``: a scan with the C parser that stops at the first excess, before any tree is built
    (malformed XML is left to the parser proper)."""
    from xml.parsers import expat

    scanner = expat.ParserCreate()
    seen = [0]

    class _TooMany(Exception):
        pass

    def start(name: str, attrs: dict[str, str]) -> None:
        seen[0] += 1
        if len(attrs) > MAX_XML_ATTRIBUTES:
            raise _TooMany(
                f"URDF element <{shown(name, 30)[1:-1]}> has {len(attrs)} attributes, more than "
                f"the {MAX_XML_ATTRIBUTES} an element may have"
            )
        if seen[0] > MAX_XML_ELEMENTS:
            raise _TooMany(f"URDF has more than {MAX_XML_ELEMENTS} XML elements")

    scanner.StartElementHandler = start
    try:
        scanner.Parse(text, True)
    except _TooMany as exc:
        return str(exc)
    except (expat.ExpatError, ValueError, UnicodeError):
        return None
    return None
