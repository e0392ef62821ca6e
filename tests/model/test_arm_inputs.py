"""Bad arguments: shapes, NaN/inf, parameters; and the Arm's accessors."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from twolink_pin import paper
from twolink_pin._validation import as_matrix, as_scalar, as_vector
from twolink_pin.exceptions import FrameNotFound, InputError, ModelError
from twolink_pin.model.arm import Arm
from twolink_pin.model.closed_form import Params

ARM = Arm.paper()
Q, V, TAU = np.array([0.1, 0.2]), np.array([0.3, -0.4]), np.array([1.0, 2.0])

#: method -> its array arguments, in order
METHODS: dict[str, tuple[str, ...]] = {
    "mass_matrix": ("q",),
    "gravity": ("q",),
    "coriolis": ("q", "v"),
    "coriolis_matrix": ("q", "v"),
    "forward_dynamics": ("q", "v", "tau"),
    "linearize": ("q", "v", "tau"),
}
VALUES = {"q": Q, "v": V, "tau": TAU}


def _call(method: str, **override: Any) -> Any:
    args = [override.get(name, VALUES[name]) for name in METHODS[method]]
    func: Callable[..., Any] = getattr(ARM, method)
    return func(*args)


@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((2, 1)), [1.0], 0.5])
def test_wrong_shape_names_argument_and_shapes(method: str, bad: Any) -> None:
    for name in METHODS[method]:
        shape = np.shape(bad)
        with pytest.raises(InputError, match=rf"^{name}: expected shape \(2,\), got shape "):
            _call(method, **{name: bad})
        assert shape != (2,)


@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("bad_value", [np.nan, np.inf, -np.inf])
def test_non_finite_names_argument(method: str, bad_value: float) -> None:
    for name in METHODS[method]:
        for index in range(2):
            arr = VALUES[name].copy()
            arr[index] = bad_value
            with pytest.raises(
                InputError,
                match=rf"^{name}: expected finite values of shape \(2,\), got .*"
                rf"\(non-finite at index {index}\)",
            ):
                _call(method, **{name: arr})


def test_non_finite_on_a_generic_arm_too() -> None:
    from twolink_pin.model.example_robots import example_robot_urdf

    arm = Arm.from_urdf(example_robot_urdf("ur5_robot"), damping=np.full(6, 0.1))
    q, v, tau = np.full(6, 0.2), np.full(6, 0.1), np.zeros(6)
    for name in ("q", "v", "tau"):
        for index in range(6):
            args = {"q": q.copy(), "v": v.copy(), "tau": tau.copy()}
            args[name][index] = np.nan
            for method in (arm.forward_dynamics, arm.linearize):
                with pytest.raises(InputError, match=rf"^{name}: .*index {index}\)"):
                    method(args["q"], args["v"], args["tau"])


def test_lists_and_ints_are_accepted() -> None:
    np.testing.assert_array_equal(ARM.gravity([0, 1]), ARM.gravity(np.array([0.0, 1.0])))
    np.testing.assert_array_equal(
        ARM.forward_dynamics([0.1, 0.2], (0.3, -0.4), [1, 2]), ARM.forward_dynamics(Q, V, TAU)
    )


def test_non_numeric_input() -> None:
    with pytest.raises(InputError, match=r"^q: expected real numbers of shape \(2,\), got dtype"):
        ARM.gravity(["a", "b"])
    with pytest.raises(InputError, match=r"^q: expected real numbers"):
        ARM.gravity(np.array([1 + 1j, 0]))


@pytest.mark.parametrize("name", ["m1", "m2", "l1", "l2"])
@pytest.mark.parametrize("value", [0.0, -0.3, np.nan, np.inf])
def test_from_params_rejects_bad_masses_and_lengths(name: str, value: float) -> None:
    with pytest.raises(ModelError, match=rf"^{name}: expected a (finite number|value > 0)"):
        kwargs: dict[str, Any] = {name: value}
        Arm.from_params(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"payload": -0.1}, r"^payload: expected a value >= 0, got -0.1"),
        ({"payload": np.nan}, r"^payload: expected a finite number, got nan"),
        ({"damping": (-0.1, 0.0)}, r"^damping\[0\]: expected a value >= 0, got -0.1"),
        ({"damping": (0.0, np.inf)}, r"^damping\[1\]: expected a finite number, got inf"),
        ({"damping": (0.1,)}, r"^damping: expected 2 numbers, got \(0.1,\)"),
        ({"g": np.nan}, r"^g: expected a finite number"),
        ({"m1": "1"}, r"^m1: expected a real number, got '1'"),
    ],
)
def test_from_params_rejects_bad_payload_damping_gravity(
    kwargs: dict[str, Any], match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        Arm.from_params(**kwargs)


def test_zero_payload_and_damping_are_fine() -> None:
    arm = Arm.from_params(payload=0.0, damping=(0.0, 0.0), g=0.0)
    assert arm.gravity_constant == 0.0
    np.testing.assert_array_equal(arm.gravity(Q), np.zeros(2))


def test_from_urdf_damping_override_checked() -> None:
    with pytest.raises(ModelError, match=r"^damping: expected shape \(2,\), got shape \(3,\)"):
        Arm.from_urdf(ARM.urdf_text, damping=[0.1, 0.2, 0.3])
    with pytest.raises(ModelError, match=r"^damping: expected values >= 0"):
        Arm.from_urdf(ARM.urdf_text, damping=[0.1, -0.2])
    arm = Arm.from_urdf(ARM.urdf_text, damping=[0.1, 0.2])
    np.testing.assert_array_equal(arm.damping, [0.1, 0.2])
    np.testing.assert_array_equal(arm.model.damping, [0.1, 0.2])


def test_from_urdf_missing_file() -> None:
    with pytest.raises(ModelError, match=r"^source: URDF file not found: 'no/such.urdf'"):
        Arm.from_urdf("no/such.urdf")


@pytest.mark.parametrize("empty", ["", "   ", "\n"])
def test_from_urdf_empty_source(empty: str) -> None:
    # once "source: URDF file not found: '.'" (Path('') is the current directory)
    with pytest.raises(
        ModelError,
        match=rf"^source: expected a URDF path or XML string, got {re.escape(repr(empty))}$",
    ):
        Arm.from_urdf(empty)


def test_from_urdf_directory_source(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"^source: expected a URDF file, got the directory '"):
        Arm.from_urdf(tmp_path)


def test_locked_joints_as_one_string_is_one_name() -> None:
    # once iterated per character: "no joint named 'i', 'j', 'n', 'o', 't'"
    one = Arm.from_urdf(ARM.urdf_text, locked_joints="joint2")
    assert one.joint_names == ["joint1"]
    assert Arm.from_urdf(ARM.urdf_text, locked_joints=["joint2"]).joint_names == ["joint1"]
    with pytest.raises(ModelError, match=r"^locked_joints: no joint named 'hand'; joints: "):
        Arm.from_urdf(ARM.urdf_text, locked_joints="hand")
    with pytest.raises(
        ModelError, match=r"^locked_joints: expected joint names \(strings\), got 2"
    ):
        Arm.from_urdf(ARM.urdf_text, locked_joints=[2])  # type: ignore[list-item]
    with pytest.raises(ModelError, match=r"^locked_joints: expected joint names or a \{name: "):
        Arm.from_urdf(ARM.urdf_text, locked_joints=3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "small", "large"),
    [({"m1": 1e300}, "joint2", "joint1"), ({"m1": 1e15}, "joint2", "joint1"),
     ({"m2": 1e-300}, "joint2", "joint1")],
)  # fmt: skip
def test_ill_conditioned_mass_matrix_blames_no_joint(
    kwargs: dict[str, float], small: str, large: str
) -> None:
    # once "mass matrix is singular ...; joint 'joint2' moves no inertia", though it does
    with pytest.raises(ModelError) as info:
        Arm.from_params(**kwargs)  # type: ignore[arg-type]
    message = str(info.value)
    assert message.startswith(
        "mass matrix is ill-conditioned at the neutral configuration: condition number "
    )
    cond = float(message.split("condition number ", 1)[1].split(" ", 1)[0])
    assert cond > 1e12
    assert "(at most 1e+12)" in message
    assert "moves no inertia" not in message
    assert f"('{small}') to " in message and f"('{large}') [kg m^2]" in message
    assert info.value.element is None


def test_a_joint_that_moves_no_inertia_is_named() -> None:
    with pytest.raises(
        ModelError,
        match=r"^mass matrix is singular at the neutral configuration: joint 'joint2' moves no "
        r"inertia about its axis \(M\[1, 1\] = 0 \[kg m\^2\]\)",
    ) as info:
        Arm.from_params(l2=1e-200)  # link 2's inertia underflows to 0
    assert info.value.element == "joint2"
    Arm.from_params(m2=1e300)  # large but well conditioned: fine


def test_frame_position_and_unknown_frame() -> None:
    np.testing.assert_allclose(ARM.frame_position([0.0, 0.0], "tip"), [0.6, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        ARM.frame_position([np.pi / 2, 0.0], "tip"), [0.0, 0.0, 0.6], atol=1e-15
    )
    with pytest.raises(FrameNotFound, match=r"frame 'hand' not found; valid frames: .*tip"):
        ARM.frame_position(Q, "hand")
    with pytest.raises(KeyError):
        ARM.frame_id("hand")


def test_accessors() -> None:
    assert (ARM.nq, ARM.nv) == (2, 2)
    assert ARM.joint_names == ["joint1", "joint2"]
    assert ARM.gravity_constant == paper.G
    assert ARM.params == Params()
    assert ARM.urdf_path is not None and ARM.urdf_path.name == "two_link.urdf"
    assert ARM.urdf_text.startswith("<?xml")
    assert Arm.from_urdf(ARM.urdf_text).params is None
    assert Arm.from_urdf(ARM.urdf_text).urdf_path is None
    assert "Arm('two_link', nv=2" in repr(ARM)
    vis = ARM.visual_model
    assert vis is not None and vis.ngeoms == 3 and ARM.visual_model_error is None


def test_copy_is_independent() -> None:
    arm = Arm.from_params(damping=(0.2, 0.1))
    twin = arm.copy()
    assert twin.model is not arm.model and twin.data is not arm.data
    twin.model.gravity.linear = np.zeros(3)
    assert arm.gravity_constant == 9.8
    np.testing.assert_array_equal(twin.damping, arm.damping)
    assert twin.params == arm.params
    np.testing.assert_array_equal(arm.mass_matrix(Q), twin.mass_matrix(Q))


def test_returned_arrays_are_not_pinocchio_buffers() -> None:
    first = ARM.forward_dynamics(Q, V, TAU)
    kept = first.copy()
    ARM.forward_dynamics(-Q, V, -TAU)
    a_mat, _ = ARM.linearize(Q, V, TAU)
    a_kept = a_mat.copy()
    ARM.linearize(-Q, V, TAU)
    np.testing.assert_array_equal(first, kept)
    np.testing.assert_array_equal(a_mat, a_kept)


def test_validation_helpers() -> None:
    assert as_vector("x", [1, 2], 2).dtype == np.float64
    with pytest.raises(InputError, match=r"^u: expected shape \(N, 2\), got shape \(3,\)"):
        as_matrix("u", np.zeros(3), (None, 2))
    with pytest.raises(InputError, match=r"^u: expected finite values of shape \(2, 2\)"):
        as_matrix("u", np.array([[0, 1], [np.nan, 0]]), (2, 2))
    assert as_matrix("u", np.zeros((5, 2)), (None, 2)).shape == (5, 2)
    with pytest.raises(InputError, match=r"^dt: expected a value > 0, got 0"):
        as_scalar("dt", 0.0, low=0.0, strict=True)
    with pytest.raises(InputError, match=r"^dt: expected a real number, got True"):
        as_scalar("dt", True)


def test_strided_and_float32_inputs_give_the_same_result() -> None:
    block = np.array([[0.1, 0.3, 1.0], [0.2, -0.4, 2.0]])
    q, v, tau = block[:, 0], block[:, 1], block[:, 2]
    assert not q.flags.c_contiguous
    expected = ARM.forward_dynamics(Q, V, TAU)
    np.testing.assert_array_equal(ARM.forward_dynamics(q, v, tau), expected)
    np.testing.assert_array_equal(ARM.linearize(q, v, tau)[0], ARM.linearize(Q, V, TAU)[0])
    np.testing.assert_allclose(
        ARM.forward_dynamics(Q.astype(np.float32), V, TAU), expected, rtol=1e-5
    )
