"""The first input of a run or session from a feedforward model: ``--u0 transfer:DIR[,DIR...]``
and ``session new --from DIR[,DIR...]``.

Each ``DIR`` is a saved :class:`~twolink_pin.transfer.FeedforwardModel` (its
``feedforward_model.json``; one directory alone), or a converged run (``run --save-transfer``)
or session directory to fit one from (:func:`~twolink_pin.transfer.load_trials`).
:func:`transfer_input` returns the prediction along the set-up's reference and the record of
where it came from (``u0_source`` in ``results.json`` and in a session's status).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from twolink_pin._validation import FloatArray
from twolink_pin.exceptions import InputError

#: the prefix of ``--u0 transfer:DIR[,DIR...]``
PREFIX = "transfer:"
#: what is identified when fitting from trial directories, unless told
DEFAULT_PARAMETERS: tuple[str, ...] = ("links",)


def is_transfer(u0: object) -> bool:
    """Whether ``u0`` is a ``transfer:...`` source."""
    return isinstance(u0, str) and u0.startswith(PREFIX)


def transfer_dirs(text: str, argument: str = "u0") -> tuple[str, ...]:
    """The directories of ``transfer:DIR[,DIR...]`` (or of a bare ``DIR[,DIR...]``).

    Raises:
        InputError: no directory named.
    """
    body = text[len(PREFIX) :] if text.startswith(PREFIX) else text
    dirs = tuple(p.strip() for p in body.split(",") if p.strip())
    if not dirs:
        raise InputError(
            f"{argument}: expected transfer:DIR[,DIR...] naming run or session directories, got "
            f"{text!r}",
            argument,
        )
    return dirs


def transfer_model(
    dirs: Sequence[str], model_arm: Any, parameters: Sequence[str] = DEFAULT_PARAMETERS
) -> Any:
    """The :class:`~twolink_pin.transfer.FeedforwardModel` the directories give: a saved one,
    else one fitted to their trials (identifying ``parameters``)."""
    from twolink_pin.transfer.feedforward_model import MODEL_JSON, FeedforwardModel
    from twolink_pin.transfer.trial_record import load_trials

    if len(dirs) == 1 and (Path(dirs[0]) / MODEL_JSON).is_file():
        return FeedforwardModel.load(dirs[0], model_arm)
    return FeedforwardModel.fit(model_arm, load_trials(dirs), tuple(parameters))


def transfer_input(
    setup: Any, dirs: Sequence[str], parameters: Sequence[str] = DEFAULT_PARAMETERS
) -> tuple[FloatArray, dict[str, Any]]:
    """``(u0 (N, nv) [N m], u0_source)``: the prediction along ``setup``'s reference.

    Raises:
        InputError: a directory without trials or model, trials of another robot or sample
            time, too few to fit (named ``trials``, ``directory`` or ``model_arm``).
    """
    model_arm = setup.model_arm()
    model = transfer_model(dirs, model_arm, parameters)
    u0 = model.predict(setup.make_reference(model_arm))
    source = {
        "kind": "transfer", "directories": [str(d) for d in dirs],
        "parameters": list(model.parameters), "estimates": dict(
            zip(model.names, (float(x) for x in model.estimates), strict=True)
        ), "report": model.report.to_dict(),
    }  # fmt: skip
    return u0, source


def plain_source(u0: str) -> dict[str, Any]:
    """``u0_source`` of ``"zero"`` or ``"model"``."""
    return {"kind": str(u0)}
