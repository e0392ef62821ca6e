"""ilc.run checks its size before it allocates anything (issue 19): a plant of 10^9 samples, a
trial record or a lifted law over the memory budget is refused naming the argument, the bytes
needed and the budget; no test here allocates more than a few kilobytes."""

from __future__ import annotations

import numpy as np
import pytest

import ilc
from ilc.memory import check_run_size, memory_budget, parse_size, run_bytes

HUGE = 10**9


def plant(n: int) -> ilc.LinearPlant:
    return ilc.LinearPlant([[0.9]], [[1.0]], [[1.0]], dt=0.01, N=n, discrete=True)


def test_a_plant_of_a_billion_samples_is_refused_before_the_reference_is_copied(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "1G")
    reference = np.broadcast_to(np.zeros(1), (HUGE, 1))  # costs nothing until copied
    message = (
        r"^plant: ilc.run needs about .* GiB for N = 1000000000 samples \(m = 1, p = 1\) and "
        r"max_trials = 2 \(working arrays .*, trial record .*, the law's matrices 0 bytes\), "
        r"over the memory budget of 1 GiB \(TWOLINK_ILC_MEMORY_BUDGET=1G\); use fewer samples"
    )
    with pytest.raises(ilc.MemoryBudgetError, match=message) as info:
        ilc.run(plant(HUGE), reference, ilc.PType(0.5), max_trials=2)
    assert info.value.argument == "plant" and info.value.budget == 2**30
    work, record = run_bytes(HUGE, 1, 1, 1, 2)
    assert info.value.needed == pytest.approx(work + record)
    assert isinstance(info.value, ValueError)  # except ValueError keeps working


def test_the_largest_share_is_the_argument_named() -> None:
    n = 2000
    with pytest.raises(ilc.MemoryBudgetError, match=r"^max_trials: .* use fewer max_trials"):
        check_run_size(plant(n), ilc.PType(0.5), 10**6, max_bytes=2**30)
    # the lifted G of N m = 2000 is 2000 x 2000: NormOptimal's and ModelInverse's setup
    for law in (ilc.NormOptimal(method="lifted"), ilc.QFilter(ilc.ModelInverse(), 5.0)):
        with pytest.raises(ilc.MemoryBudgetError, match=r"^law: .* the law's matrices") as info:
            ilc.run(plant(n), np.zeros(n), law, max_trials=2, max_bytes=64 * 2**20)
        assert info.value.argument == "law" and info.value.needed > 64 * 2**20
    # the Riccati method is O(N): the same run fits
    check_run_size(plant(n), ilc.NormOptimal(method="riccati"), 2, max_bytes=64 * 2**20)


def test_the_lifted_estimate_is_the_closed_form_of_its_matrices() -> None:
    n, m, p = 300, 2, 3
    lifted = ilc.NormOptimal(method="lifted").setup_bytes(n, m, p, 4)
    assert lifted == pytest.approx(8 * (2 * (n * p) * (n * m) + 4 * (n * m) ** 2))
    averaged = ilc.TrialAveraging(ilc.NormOptimal(method="lifted"), 3).setup_bytes(n, m, p, 4)
    assert averaged == pytest.approx(lifted + 8 * 3 * n * p)
    assert ilc.PType(0.5).setup_bytes(n, m, p, 4) == 0.0


def test_a_run_within_the_budget_runs() -> None:
    result = ilc.run(
        plant(50), np.linspace(0.0, 1.0, 50), ilc.PType(0.5), max_trials=3, max_bytes=2**20
    )
    assert result.n_trials == 3


@pytest.mark.parametrize(
    ("max_bytes", "message"),
    [(0, r"^max_bytes: expected a number > 0, got 0"),
     (float("nan"), r"^max_bytes: expected a number > 0, got nan"),
     ("1G", r"^max_bytes: expected a number > 0, got '1G'"),
     (True, r"^max_bytes: expected a number > 0, got True")],
)  # fmt: skip
def test_a_bad_budget_is_named(max_bytes: object, message: str) -> None:
    with pytest.raises(ilc.ILCValueError, match=message) as info:
        ilc.run(plant(5), np.zeros(5), ilc.PType(0.5), max_bytes=max_bytes)  # type: ignore[arg-type]
    assert info.value.argument == "max_bytes"


def test_the_budget_rules_are_twolink_pins(monkeypatch: pytest.MonkeyPatch) -> None:
    from twolink_pin.exceptions import InputError
    from twolink_pin.experiments import memory_budget as robot_side

    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "500M")
    assert (
        memory_budget()
        == robot_side.memory_budget()
        == (500 * 2**20, "TWOLINK_ILC_MEMORY_BUDGET=500M")
    )
    assert parse_size("8GiB") == robot_side.parse_size("8GiB") == 8 * 2**30
    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "lots")
    with pytest.raises(ilc.ILCValueError, match=r"^TWOLINK_ILC_MEMORY_BUDGET: expected a size"):
        memory_budget()
    with pytest.raises(InputError, match=r"^TWOLINK_ILC_MEMORY_BUDGET: expected a size") as e:
        robot_side.memory_budget()
    assert e.value.argument == "TWOLINK_ILC_MEMORY_BUDGET"
