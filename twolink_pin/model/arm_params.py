"""The parameters of :meth:`Arm.from_params <twolink_pin.Arm.from_params>`, checked, and the
URDF text they give (:mod:`twolink_pin.model.urdf_template`).

Every parameter is a finite real number in its range, named in the
:class:`~twolink_pin.exceptions.ModelError` with its value: masses and lengths > 0, lengths at
most :data:`~twolink_pin.model.model_bounds.MAX_OFFSET` [m], the payload and ``g`` >= 0 (``g`` at
most :data:`~twolink_pin.model.model_bounds.MAX_GRAVITY`), two damping values in
``[0, MAX_DAMPING]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from twolink_pin._validation import as_scalar
from twolink_pin.exceptions import ModelError
from twolink_pin.model import urdf_template
from twolink_pin.model.closed_form import Params
from twolink_pin.model.model_bounds import MAX_DAMPING, MAX_GRAVITY, MAX_OFFSET, at_most, shown


def params_urdf(
    m1: float, m2: float, l1: float, l2: float, g: float, payload: float,
    damping: Sequence[float],
) -> tuple[str, Params]:  # fmt: skip
    """The two-link arm's URDF text and its :class:`~twolink_pin.model.closed_form.Params`.

    Args:
        m1: mass of link 1 [kg], > 0.
        m2: mass of link 2 [kg], > 0.
        l1: length of link 1 [m], in ``(0, MAX_OFFSET]``.
        l2: length of link 2 [m], in ``(0, MAX_OFFSET]``.
        g: gravity [m/s^2], in ``[0, MAX_GRAVITY]``.
        payload: point mass at the tip of link 2 [kg], >= 0.
        damping: viscous damping of joints 1 and 2 [N m s/rad], each in ``[0, MAX_DAMPING]``.

    Raises:
        ModelError: a parameter that is not a finite number or out of range, named with its
            value (its ``argument`` is the parameter's name).
    """
    values = {
        name: as_scalar(name, value, low=0.0, strict=True, error=ModelError)
        for name, value in (("m1", m1), ("m2", m2), ("l1", l1), ("l2", l2))
    }
    for name in ("l1", "l2"):
        at_most(name, values[name], MAX_OFFSET, "m")
    payload_ = as_scalar("payload", payload, low=0.0, error=ModelError)
    g_ = as_scalar("g", g, low=0.0, error=ModelError)
    at_most("g", g_, MAX_GRAVITY, "m/s^2")
    if isinstance(damping, (str, bytes)) or len(np.shape(damping)) != 1 or len(damping) != 2:
        raise ModelError(f"damping: expected 2 numbers, got {shown(damping)}", argument="damping")
    damp = [as_scalar(f"damping[{i}]", d, low=0.0, error=ModelError) for i, d in enumerate(damping)]
    for i, d in enumerate(damp):
        at_most(f"damping[{i}]", d, MAX_DAMPING, "N m s/rad")
    text = urdf_template.render(
        values["m1"], values["m2"], values["l1"], values["l2"], payload_, (damp[0], damp[1])
    )
    return text, Params(**values, g=g_, payload=payload_)
