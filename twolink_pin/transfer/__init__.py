"""Learn once, move anywhere: a feedforward model fitted to converged trials, predicting the
feedforward of motions never learned.

    >>> from twolink_pin.transfer import FeedforwardModel, load_trials  # doctest: +SKIP
    >>> trials = load_trials(["runs/a"])                              # doctest: +SKIP
    >>> model = FeedforwardModel.fit(model_arm, trials, "payload@tool0")  # doctest: +SKIP
    >>> u0 = model.predict(new_reference)                             # doctest: +SKIP

See ``docs/transfer.md``.
"""

from __future__ import annotations

from twolink_pin.transfer.feedforward_model import FeedforwardModel
from twolink_pin.transfer.transfer_report import TransferReport
from twolink_pin.transfer.trial_record import (
    TransferTrial,
    load_trials,
    save_trial,
    trial_from_result,
    trial_from_session,
)

__all__ = ["FeedforwardModel", "TransferReport", "TransferTrial", "load_trials", "save_trial",
           "trial_from_result", "trial_from_session"]  # fmt: skip
