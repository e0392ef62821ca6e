"""The validation toolkit of twolink_pin (``twolink_pin._validation``): one rule per kind of
argument, messages that name the argument and what was expected, and ``.argument`` set."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from twolink_pin._validation import (
    as_choice,
    as_index,
    as_int,
    as_matrix,
    as_scalar,
    as_seed,
    as_vector,
    as_weight,
)
from twolink_pin.exceptions import InputError, ModelError


@pytest.mark.parametrize("value", [0, 3, np.int64(7), np.uint8(2)])
def test_as_int_accepts_python_and_numpy_integers(value: Any) -> None:
    out = as_int("n", value, minimum=0)
    assert out == int(value) and type(out) is int


@pytest.mark.parametrize(
    ("value", "minimum", "message"),
    [
        (True, 0, r"^n: expected an integer >= 0, got True$"),
        (1.0, 0, r"^n: expected an integer >= 0, got 1\.0$"),
        ("3", 0, r"^n: expected an integer >= 0, got '3'$"),
        (0, 1, r"^n: expected an integer >= 1, got 0$"),
        (None, None, r"^n: expected an integer, got None$"),
    ],
)
def test_as_int_rejects_bools_floats_and_small_values(
    value: Any, minimum: int | None, message: str
) -> None:
    with pytest.raises(InputError, match=message) as info:
        as_int("n", value, minimum=minimum)
    assert info.value.argument == "n"


def test_as_index_counts_negative_indices_from_the_end() -> None:
    assert [as_index("k", k, 3) for k in (-3, -1, 0, 2)] == [0, 2, 0, 2]
    with pytest.raises(InputError, match=r"^k: expected an index in \[-3, 2\], got 3$") as info:
        as_index("k", 3, 3)
    assert info.value.argument == "k"
    with pytest.raises(InputError, match=r"^k: expected an integer index, got False$"):
        as_index("k", False, 3)


def test_as_choice_lists_every_option() -> None:
    assert as_choice("mode", "b", ("a", "b")) == "b"
    with pytest.raises(InputError, match=r"^mode: expected 'a', 'b' or 'c', got 'd'$") as info:
        as_choice("mode", "d", ("a", "b", "c"))
    assert info.value.argument == "mode"
    with pytest.raises(InputError, match=r"^mode: expected 'a' or 'b', got \['a'\]$"):
        as_choice("mode", ["a"], ("a", "b"))
    with pytest.raises(InputError, match=r"^mode: expected 'a', got 1$"):
        as_choice("mode", 1, ("a",))


def test_as_seed_is_one_rule_with_streams_as_an_option() -> None:
    assert as_seed("seed", None) is None
    assert as_seed("seed", np.int64(5)) == 5 and type(as_seed("seed", np.int64(5))) is int
    for bad in (-1, True, 1.5, [1, 2], np.random.default_rng(0)):
        with pytest.raises(InputError, match=r"^seed: expected an integer >= 0 or None, got "):
            as_seed("seed", bad)
    rng, seq = np.random.default_rng(0), np.random.SeedSequence(1)
    assert as_seed("seed", rng, streams=True) is rng
    assert as_seed("seed", seq, streams=True) is seq
    with pytest.raises(
        InputError,
        match=r"^s: expected an integer >= 0, None, a SeedSequence or a Generator, got -1$",
    ) as info:
        as_seed("s", -1, streams=True)
    assert info.value.argument == "s"


def test_as_weight_gives_the_symmetric_matrix() -> None:
    np.testing.assert_array_equal(as_weight("w", 2.0, 3, definite=True), 2.0 * np.eye(3))
    np.testing.assert_array_equal(as_weight("w", [1.0, 2.0], 2, definite=True), np.diag([1, 2]))
    full = as_weight("w", [[2.0, 1.0], [1.0, 2.0]], 2, definite=True)
    np.testing.assert_array_equal(full, full.T)
    # one rule with ilc's (issue 17): an asymmetric matrix is refused, not symmetrised
    with pytest.raises(InputError, match="w: expected a symmetric positive-definite matrix"):
        as_weight("w", [[2.0, 1.0], [0.0, 2.0]], 2, definite=True)
    assert as_weight("w", 0.0, 2, definite=False).shape == (2, 2)  # PSD: zero is fine
    assert as_weight("w", [1.0, 2.0, 3.0], definite=True).shape == (3,)  # size not known yet


@pytest.mark.parametrize(
    ("value", "n", "definite", "message"),
    [
        (0.0, 2, True, r"^w: expected a positive weight, got 0\.0$"),
        (
            [1.0, -1.0],
            2,
            False,
            r"^w: expected non-negative diagonal entries, got \[1\.0, -1\.0\]$",
        ),
        (np.ones(3), 2, True, r"^w: expected a scalar, shape \(2,\) or \(2, 2\), got \(3,\)"),
        (
            np.ones((2, 3)),
            None,
            True,
            r"^w: expected a scalar, a vector or a square matrix, got shape",
        ),
        (float("nan"), 2, True, r"^w: expected finite values, got 1 NaN/inf of 1$"),
        ("heavy", 2, True, r"^w: expected a real numeric array, got str"),
    ],
)
def test_as_weight_names_what_is_wrong(
    value: Any, n: int | None, definite: bool, message: str
) -> None:
    with pytest.raises(InputError, match=message) as info:
        as_weight("w", value, n, definite=definite)
    assert info.value.argument == "w"


@pytest.mark.parametrize("error", [InputError, ModelError])
@pytest.mark.parametrize("value", ["x", float("inf"), -1.0])
def test_as_scalar_sets_the_argument_for_either_error(
    error: type[InputError] | type[ModelError], value: Any
) -> None:
    with pytest.raises(error, match=r"^g: expected a") as info:
        as_scalar("g", value, low=0.0, error=error)
    assert info.value.argument == "g"
    if isinstance(info.value, ModelError):
        assert info.value.element is None  # a parameter, not a link or joint


def test_array_helpers_set_the_argument() -> None:
    for call in (
        lambda: as_vector("q", [1.0, 2.0, 3.0], 2),
        lambda: as_vector("q", [np.nan, 0.0], 2),
        lambda: as_matrix("q", np.zeros((3, 3)), (None, 2)),
    ):
        with pytest.raises(InputError) as info:
            call()
        assert info.value.argument == "q"
