"""One meaning of ``tol`` (issue 17): the tolerance of the stop rule ``stop`` names, ``"max"`` or
``"rms"``; ``ILCSetup(tol=)``, ``Experiment`` and the CLI's ``--tol`` are the rule ``"rms"`` with
the same default as ``ilc.run(stop="rms")``; ``ilc.run`` without ``stop`` still means ``"max"``
but warns (the deprecated spelling)."""

from __future__ import annotations

import numpy as np
import pytest

import ilc
from ilc.runner import TOLERANCES
from twolink_pin import ILCSetup
from twolink_pin.cli import build_parser
from twolink_pin.experiments.experiment import Experiment


def _plant() -> ilc.LinearPlant:
    return ilc.LinearPlant([[0.5]], [[1.0]], [[1.0]], 0.1, 20, discrete=True)


def _reference() -> np.ndarray:
    return np.sin(np.linspace(0.0, 3.0, 20))[:, None]


def test_run_without_stop_warns_and_keeps_the_max_rule() -> None:
    with pytest.warns(DeprecationWarning, match=r"ilc.run: stop not given; it means 'max'"):
        old = ilc.run(_plant(), _reference(), ilc.PType(0.5), max_trials=30, warn_initial=False)
    new = ilc.run(
        _plant(), _reference(), ilc.PType(0.5), max_trials=30, warn_initial=False, stop="max"
    )
    assert (old.stop, old.tol) == ("max", 0.05)
    assert old.n_trials == new.n_trials
    assert old.max_error[-1] < 0.05 <= old.max_error[-2]  # stopped on max |e|


def test_each_rule_has_its_default_tolerance() -> None:
    for stop, tol in (("max", 0.05), ("rms", 1e-6)):
        res = ilc.run(
            _plant(), _reference(), ilc.PType(0.5), max_trials=200, warn_initial=False, stop=stop
        )
        assert (res.stop, res.tol) == (stop, tol) == (stop, TOLERANCES[stop])
        measure = res.max_error if stop == "max" else res.rms_error
        assert res.status == "converged"
        assert measure[-1] < tol <= measure[-2]


def test_setup_experiment_and_cli_mean_the_rms_rule_with_run_s_default() -> None:
    run_args = build_parser().parse_args(["run", "--law", "pd"])
    from_arms = Experiment.from_arms.__kwdefaults__ or {}
    assert ILCSetup().tol == run_args.tol == from_arms["tol"] == TOLERANCES["rms"] == 1e-6


def test_an_experiment_stops_on_the_rms() -> None:
    res = ILCSetup(trials=3, tol=1e-2, horizon=0.5).resolve().run()
    assert res.stop == "rms"
    below = np.flatnonzero(res.rms_error < 1e-2)
    assert res.status != "converged" or below[0] == len(res.rms_error) - 1


def test_a_bad_stop_or_tol_is_named() -> None:
    with pytest.raises(ilc.ILCValueError, match=r"stop: expected one of \('max', 'rms'\)") as info:
        ilc.run(_plant(), _reference(), ilc.PType(0.5), stop="mean", warn_initial=False)
    assert info.value.argument == "stop"
    with pytest.raises(ilc.ILCValueError, match="tol: ") as info:
        ilc.run(_plant(), _reference(), ilc.PType(0.5), tol=-1.0, stop="rms", warn_initial=False)
    assert info.value.argument == "tol"
