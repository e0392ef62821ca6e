"""The model-based law on the linear plant is refused (LawSpec, ILCSetup.run, the CLI)."""

from __future__ import annotations

from pathlib import Path

import pytest

from twolink_pin.cli import main
from twolink_pin.exceptions import InputError
from twolink_pin.experiments.setup import ILCSetup, LawSpec

MESSAGE = r"law: 'model-based' needs plant 'nonlinear' .*got plant 'linear'; .*'norm-optimal'"


def test_the_model_based_law_refuses_the_linear_plant() -> None:
    setup = ILCSetup(law=LawSpec("model-based"), plant="linear", reference="step", horizon=0.1)
    with pytest.raises(InputError, match=MESSAGE) as info:
        setup.law.check_plant(setup.plant)
    assert info.value.argument == "law"
    _, model = setup.arms()
    with pytest.raises(InputError, match=MESSAGE):  # no silent norm-optimal law any more
        setup.law.build(setup, model)
    with pytest.raises(InputError, match=MESSAGE):
        setup.run()
    LawSpec("model-based").check_plant("nonlinear")
    LawSpec("norm-optimal").check_plant("linear")  # what to use there


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--law", "model-based", "--plant", "linear", "--quiet"],
        ["sweep", "--laws", "pd,model-based", "--plant", "linear", "--no-progress"],
    ],
)
def test_cli_exits_1_with_one_line_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"twolink-ilc {argv[0]}: error: law: 'model-based' needs plant")
    assert not out.exists()  # nothing created: the pair is refused before any output


def test_a_law_name_is_its_lawspec_and_u_max_names_itself() -> None:
    assert ILCSetup(law="p").law == LawSpec("p")
    setup = ILCSetup(law=LawSpec("model-based-constrained", u_max=(1.0, 2.0, 3.0)), horizon=0.2)
    with pytest.raises(InputError, match=r"^u_max: expected a scalar or \(2,\)") as info:
        setup.run()
    assert info.value.argument == "u_max"


@pytest.mark.parametrize("name", ["u_max", "du_max"])
def test_the_clipped_law_names_the_limit_of_the_wrong_length(name: str) -> None:
    setup = ILCSetup(law=LawSpec("model-based-clipped", **{name: (1.0, 2.0, 3.0)}), horizon=0.2)
    with pytest.raises(InputError, match=rf"^{name}: expected a scalar or \(2,\) \(one per joint"
                       r"\), got shape \(3,\)") as info:  # fmt: skip
        setup.run()
    assert info.value.argument == name


def test_a_torque_limit_on_a_law_that_ignores_it_is_refused() -> None:
    message = r"^u_max: only the laws 'model-based-constrained', 'model-based-clipped' take a "
    with pytest.raises(InputError, match=message + r"torque limit, got law 'p'") as info:
        LawSpec("p", u_max=(1.0, 2.0, 3.0))
    assert info.value.argument == "u_max"
