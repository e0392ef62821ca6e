"""simulate(...) on hostile numeric input (issue 14, robot side): a typed InputError naming the
argument, never numpy's "truth value of an array is ambiguous", a silently dropped imaginary
part or a leaked overflow warning.

The fixes are in ``twolink_pin/sim/options.py`` (``max_speed`` checked as a real scalar before
the ``inf`` test), ``prepare.py`` (complex torques refused before the float cast) and
``records.py`` (noise deviations bounded by ``NOISE_MAX``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from twolink_pin import Arm, Noise, RolloutOptions, simulate
from twolink_pin._validation import as_matrix, as_vector
from twolink_pin.exceptions import InputError, ModelError, SimulationError

ARM = Arm.paper()
U = np.zeros((20, 2))
DT = 1e-3


def test_the_shared_helpers_refuse_complex_values() -> None:
    with pytest.raises(InputError, match=r"^U: expected real numbers of shape \(N, 2\), got "
                       r"dtype complex128"):  # fmt: skip
        as_matrix("U", U + 1j, (None, 2))
    with pytest.raises(InputError, match=r"^q0: expected real numbers of shape \(2,\), got "
                       r"dtype complex128"):  # fmt: skip
        as_vector("q0", np.array([1j, 0.0]), 2)


def test_complex_initial_state_is_an_input_error() -> None:
    with pytest.raises(InputError, match=r"^q0: expected real numbers"):
        simulate(ARM, U, DT, q0=[1j, 0.0])


def test_an_array_max_speed_is_an_input_error() -> None:
    with pytest.raises(InputError, match=r"^max_speed: expected a real number, got array"):
        RolloutOptions(max_speed=np.array([1.0, 2.0]))  # type: ignore[arg-type]


def test_complex_torques_are_refused_not_truncated() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"^U: expected real numbers.*complex"):
            simulate(ARM, U + 1j, DT)


def test_huge_process_noise_leaks_no_overflow_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises((InputError, SimulationError), match=r"process"):
            options = RolloutOptions(noise=Noise(process=1e308))
            simulate(ARM, U, DT, options=options, seed=1, on_divergence="flag")


# -- issue 19: text, booleans, masked arrays, ragged lists; dicts of joints; sizes first ---------

BAD_U = {
    "ragged": lambda n: [[0.0, 0.0]] * (n - 1) + [[0.0]],
    "text": lambda n: np.full((n, 2), "1"),
    "text list": lambda n: [["0.5", "0.5"]] * n,
    "booleans": lambda n: np.ones((n, 2), dtype=bool),
    "masked": lambda n: np.ma.masked_array(np.zeros((n, 2)), mask=np.zeros((n, 2))),
}
MESSAGES = {
    "ragged": r"^U: expected real numbers, got list",
    "text": r"^U: expected real numbers, got ndarray of text or booleans",
    "text list": r"^U: expected real numbers, got list of text or booleans",
    "booleans": r"^U: expected real numbers, got ndarray of text or booleans",
    "masked": r"^U: expected a plain array, got a masked array \(fill it first",
}


def test_seeded_bad_torques_are_refused_naming_u() -> None:
    rng = np.random.default_rng(19)  # issue 19's seed: which kinds, which lengths
    for _ in range(12):
        kind = str(rng.choice(sorted(BAD_U)))
        n = int(rng.integers(2, 40))
        with pytest.raises(InputError, match=MESSAGES[kind]) as info:
            simulate(ARM, BAD_U[kind](n), DT)
        assert info.value.argument == "U", kind


@pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")
def test_a_matrix_is_an_array_and_text_is_not_a_reference() -> None:
    a = simulate(ARM, np.matrix(U), DT)
    b = simulate(ARM, U, DT)
    np.testing.assert_allclose(a.q, b.q, rtol=0.0, atol=0.0)
    with pytest.raises(
        InputError, match=r"^q0: expected real numbers, got list of text or booleans"
    ):
        simulate(ARM, U, DT, q0=["0.1", "0.2"])


def test_damping_and_armature_take_a_dict_of_joints() -> None:
    arm = ARM.with_damping({"joint1": 1.5})
    assert arm.damping[0] == 1.5 and arm.damping[1] == ARM.damping[1]
    assert ARM.with_armature({"joint2": 0.1}).armature.tolist() == [0.0, 0.1]
    with pytest.raises(ModelError, match=r"damping: expected joint names from joint1, joint2, "
                       r"got 'elbow'") as info:  # fmt: skip
        ARM.with_damping({"elbow": 1.0})
    assert info.value.argument == "damping"
    with pytest.raises(ModelError, match=r"armature\['joint1'\]: expected real numbers, got '1'"):
        ARM.with_armature({"joint1": "1"})


def test_rollout_options_refuse_truthy_strict_and_huge_substeps() -> None:
    with pytest.raises(InputError, match=r"^strict: expected True or False, got 'yes'") as info:
        RolloutOptions(strict="yes")  # type: ignore[arg-type]
    assert info.value.argument == "strict"
    with pytest.raises(InputError, match=r"^substeps: expected an integer from 1 to 1000, got"):
        RolloutOptions(substeps=10**7)


def test_from_urdf_package_dirs_none_or_one_path() -> None:
    text = ARM.urdf_text
    assert Arm.from_urdf(text, package_dirs=None).nv == 2
    assert Arm.from_urdf(text, package_dirs="urdf").nv == 2
    with pytest.raises(InputError, match=r"^package_dirs: expected directory paths, got") as e:
        Arm.from_urdf(text, package_dirs=[1])  # type: ignore[list-item]
    assert e.value.argument == "package_dirs"


def test_a_rollout_too_large_is_refused_before_it_is_allocated(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("TWOLINK_ILC_MEMORY_BUDGET", "64M")
    huge = np.broadcast_to(np.zeros(2), (10**8, 2))  # costs nothing until copied
    with pytest.raises(InputError, match=r"^U: a rollout of 1 x 100000000 samples on 2 joints "
                       r"needs about .*, over the memory budget of 64 MiB") as info:  # fmt: skip
        simulate(ARM, huge, DT)
    assert info.value.argument == "U"


def test_a_model_with_no_joint_is_refused() -> None:
    import pinocchio as pin

    with pytest.raises(InputError, match=r"^arm: expected a model with at least one joint") as e:
        simulate(pin.Model(), np.zeros((5, 0)), DT)
    assert e.value.argument == "arm"


def test_an_absurd_finite_torque_is_named_as_u() -> None:
    from twolink_pin import simulate_batch
    from twolink_pin.sim.divergence import torque_bound

    message = (
        r"^U: expected torques the integration can take \(below about .* N m here; a tenth of "
        r"that, held for one sample of 0\.001 s, already drives the arm to max_speed = 1000 "
        r"rad/s\), got 1e\+308 N m at sample 3 on 'joint2'; the rollout diverged at sample 4"
    )
    u = U.copy()
    u[3, 1] = 1e308
    with pytest.raises(SimulationError, match=message) as info:
        simulate(ARM, u, DT)
    assert info.value.argument == "U" and info.value.step == 4
    with pytest.raises(SimulationError, match=r"^simulate_batch: trial 1 of 2: U: ") as info:
        simulate_batch(ARM, np.stack([U, u]), DT, on_divergence="raise")
    assert info.value.argument == "U"
    # the bound is the closed form: |tau| dt / lambda_max(M(q0)) = max_speed
    mass = ARM.mass_matrix(np.zeros(2))
    bound = torque_bound(ARM.model, np.zeros(2), DT, 1000.0)
    assert bound == pytest.approx(np.linalg.eigvalsh(mass)[-1] * 1000.0 / DT, rel=1e-9)


def test_a_divergence_the_torques_do_not_explain_names_no_argument() -> None:
    # 1 kN m diverges the paper arm (speed past a 50 rad/s guard) but is far below the bound
    options = RolloutOptions(max_speed=50.0)
    with pytest.raises(SimulationError, match=r"^simulation diverged at sample") as info:
        simulate(ARM, np.full((20, 2), 1e3), DT, options=options)
    assert info.value.argument is None


def test_an_empty_list_of_arms_is_named() -> None:
    from twolink_pin import simulate_batch

    with pytest.raises(InputError, match=r"^arm_or_arms: expected an arm or a non-empty list"
                       r" of arms, got \[\]") as info:  # fmt: skip
        simulate_batch([], np.zeros((1, 5, 2)), DT)
    assert info.value.argument == "arm_or_arms"
