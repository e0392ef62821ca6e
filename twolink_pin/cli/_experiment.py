"""The experiment of ``run``, ``sweep`` and ``robustness``, resolved once from the options:
:func:`resolve_experiment` (:meth:`ILCSetup.resolve <twolink_pin.ILCSetup.resolve>` with each
problem named by its flag).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from twolink_pin.cli._common import FLAGS, flag_errors
from twolink_pin.cli._law_options import check_law_options
from twolink_pin.exceptions import InputError

__all__ = ["resolve_experiment"]


def resolve_experiment(
    setup: Any, laws: Sequence[str] | None = None, *, check_feedback: bool = True
) -> Any:
    """The :class:`~twolink_pin.experiments.experiment.Experiment` of ``setup``, built once
    before anything runs or is written, every problem named by its flag: the arms (robot,
    locked joints, edits), the memory a run needs (:meth:`~twolink_pin.experiments.setup.
    ILCSetup.check_size`), the reference (limits, file: read once), the gains (one per joint,
    finite), the law options of ``laws`` (default ``[setup.law.name]``: ``--lead``,
    ``--q-order``, ``--gain``), the sampled PD loop on the true arm (unless not
    ``check_feedback``) and ``--adapt``.

    Raises:
        InputError: the first problem, named by its flag.
    """
    stage_flags = {"model_arm": "--model", "true_arm": "--true", "gains": _gain_flag(setup)}
    if getattr(setup, "effects", ""):  # the effects checked against the true arm by the plant
        stage_flags["plant"] = "--effects"

    def before_law(gains: Any) -> None:
        _check_gains(setup, gains)
        check_law_options(setup, gains, [setup.law.name] if laws is None else laws)

    return setup.resolve(
        stage=lambda name: flag_errors(stage_flags.get(name)), names=FLAGS,
        before_law=before_law, check_feedback=check_feedback,
    )  # fmt: skip


def _gain_flag(setup: Any) -> str:
    """The flag that set the PD gains: the design's, else ``--fb-kp``."""
    if setup.wn is not None:
        return "--fb-wn"
    return "--fb-zeta" if setup.zeta is not None else "--fb-kp"


def _check_gains(setup: Any, gains: Any) -> None:
    """The PD gains as designed (``--fb-wn``, ``--fb-zeta``) must be finite."""
    import numpy as np

    kp, kd = gains
    flag = "--fb-wn" if setup.wn is not None else "--fb-zeta" if setup.zeta is not None else None
    if flag is not None and not (np.all(np.isfinite(kp)) and np.all(np.isfinite(kd))):
        from twolink_pin.learning.feedback_design import DEFAULT_WN, DEFAULT_ZETA

        wn = DEFAULT_WN if setup.wn is None else setup.wn
        zeta = DEFAULT_ZETA if setup.zeta is None else setup.zeta
        raise InputError(
            f"{flag}: the PD gains designed with --fb-wn {wn:g} rad/s and --fb-zeta {zeta:g} "
            f"are not finite (kp {kp.tolist()}, kd {kd.tolist()}); expected a smaller {flag}",
            flag,
        )
