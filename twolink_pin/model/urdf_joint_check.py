"""The checks of one URDF ``<joint>``: type, origin, axis, limits, mimic and dynamics.

:func:`check_joint` is run by :func:`twolink_pin.model.urdf_check.check_urdf` on every joint
and raises a :class:`~twolink_pin.exceptions.ModelError` naming the joint: an unknown or
unsupported type (``floating`` and ``planar``), a non-finite or absurd origin, an axis that is
zero or cannot be normalised, a revolute or prismatic joint without ``<limit>``, a prismatic
joint without a travel (``lower < upper`` [m]; its effort is in N, its velocity in m/s), a
limit that is not finite, negative effort or velocity limits, ``lower > upper``, an unlocked
``<mimic>``, negative damping or friction, or damping beyond
:data:`~twolink_pin.model.model_bounds.MAX_DAMPING`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Collection

from twolink_pin.exceptions import ModelError
from twolink_pin.model.model_bounds import MAX_DAMPING, at_most, check_origin, floats, shown

#: Joint types a moving joint of an arm may have.
SUPPORTED_TYPES = ("revolute", "continuous", "prismatic")
#: Joint types that may be locked (removed after parsing).
LOCKABLE_TYPES = ("revolute", "continuous", "prismatic")
#: Every joint type of URDF.
_KNOWN_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Units of a rotary joint's effort and velocity limits.
_ROTARY_UNITS = (("effort", "N m"), ("velocity", "rad/s"))


def _check_axis(joint: ET.Element, name: str) -> None:
    axis_el = joint.find("axis")
    raw = None if axis_el is None else axis_el.get("xyz")
    axis = floats(raw, 3, f"joint {name!r} axis", name, "1 0 0")
    if math.hypot(*axis) == 0.0:
        raise ModelError(f"joint {name!r}: axis is zero", name)
    norm2 = sum(x * x for x in axis)  # as Pinocchio normalises it
    if not 1e-200 < norm2 < math.inf:
        raise ModelError(
            f"joint {name!r}: axis xyz={shown(raw)} cannot be normalised (its squared length "
            f"{norm2:g} under- or overflows); expected a direction of moderate length",
            name,
        )


def _check_limit(joint: ET.Element, name: str, jtype: str) -> None:
    limit = joint.find("limit")
    if jtype in ("revolute", "prismatic") and limit is None:
        raise ModelError(f"joint {name!r}: a {jtype} joint needs a <limit> element", name)
    if limit is None:
        return
    bounds = {}
    for key in ("lower", "upper", "effort", "velocity"):
        if limit.get(key) is not None:
            (bounds[key],) = floats(limit.get(key), 1, f"joint {name!r} limit {key}", name, "")
        elif key in ("effort", "velocity") and jtype != "continuous":
            raise ModelError(f"joint {name!r}: <limit> has no {key}", name)
    units = (("effort", "N"), ("velocity", "m/s")) if jtype == "prismatic" else _ROTARY_UNITS
    for key, unit in units:
        if bounds.get(key, 0.0) < 0:
            raise ModelError(
                f"joint {name!r}: limit {key}={bounds[key]:g} is negative; expected a value "
                f">= 0 [{unit}]",
                name,
            )
    lower, upper = bounds.get("lower", 0.0), bounds.get("upper", 0.0)  # URDF defaults: 0
    if jtype == "prismatic" and not lower < upper:
        raise ModelError(
            f"joint {name!r}: a prismatic joint needs a travel: <limit lower=... upper=...> "
            f"[m] with lower < upper, got lower={lower:g}, upper={upper:g}",
            name,
        )
    if jtype != "continuous" and lower > upper:
        raise ModelError(
            f"joint {name!r}: limit lower={lower:g} is above upper={upper:g}; expected "
            "lower <= upper",
            name,
        )


def check_joint(joint: ET.Element, name: str, locked: Collection[str]) -> str:
    """Validate one joint's attributes (see the module docstring); return its type.

    Raises:
        ModelError: naming the joint and the problem.
    """
    jtype = joint.get("type")
    if jtype not in _KNOWN_TYPES:
        raise ModelError(f"joint {name!r}: unknown joint type {shown(jtype)}", name)
    if jtype != "fixed" and jtype not in SUPPORTED_TYPES:  # floating or planar: not lockable
        raise ModelError(
            f"joint {name!r} has type {jtype!r}; only revolute, continuous, prismatic and "
            "fixed joints are supported (a fixed-base arm: make it 'fixed' to weld that link "
            "to its parent)",
            name,
        )
    if name in locked and jtype not in LOCKABLE_TYPES:
        raise ModelError(f"joint {name!r} of type {jtype!r} cannot be locked", name)
    check_origin(joint, f"joint {name!r}", name)
    if jtype != "fixed":
        _check_axis(joint, name)
    _check_limit(joint, name, jtype)
    mimic = joint.find("mimic")
    if mimic is not None and jtype != "fixed" and name not in locked:
        raise ModelError(
            f"joint {name!r} mimics joint {shown(mimic.get('joint'))} (<mimic>), which the "
            "model cannot follow: it would move independently and give wrong dynamics; lock it "
            f"with locked_joints=[{name!r}]",
            name,
        )
    dyn = joint.find("dynamics")
    if dyn is not None:
        if dyn.get("damping") is None and dyn.get("friction") is None:
            raise ModelError(f"joint {name!r}: <dynamics> has neither damping nor friction", name)
        for key in ("damping", "friction"):
            if dyn.get(key) is not None:
                (val,) = floats(dyn.get(key), 1, f"joint {name!r} {key}", name, "")
                if val < 0:
                    raise ModelError(f"joint {name!r}: negative {key} {val:g}", name)
                if key == "damping":
                    unit = "N s/m" if jtype == "prismatic" else "N m s/rad"
                    at_most(f"joint {name!r} damping", val, MAX_DAMPING, unit, name)
    return str(jtype)
