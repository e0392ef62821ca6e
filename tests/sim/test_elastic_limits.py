"""The stability limits of elastic joints warned at set-up: the warning comes exactly where the
rollout diverges (RK4 on the fastest spring mode, the sampled PD loop on the motor inertia),
names the joint and says what to change; a set-up inside both limits is silent."""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from twolink_pin import Effects, JointElasticity, PDFeedback, RolloutOptions, simulate
from twolink_pin.exceptions import ModelWarning
from twolink_pin.experiments.setup import ILCSetup
from twolink_pin.sim.elastic_limits import RK4_LIMIT, elastic_limit_messages
from twolink_pin.sim.references import quintic_reference

HANG = np.array([-np.pi / 2, 0.3])


def _model() -> Any:
    model = ILCSetup().model_arm().model.copy()
    model.damping[:] = 0.0
    model.armature[:] = 0.0
    return model


def _fastest_mode(model: Any, k: float, b: float, q: np.ndarray) -> float:
    """sqrt of the largest eigenvalue of the linearised spring system, computed here apart."""
    import pinocchio as pin

    m = pin.crba(model, model.createData(), q)
    m = np.triu(m) + np.triu(m, 1).T
    # link M qdd = K (th - q), motor b thdd = -K (th - q): the modes of (q, th)
    mass = np.diag(np.r_[np.zeros(2), [b, b]])
    mass[:2, :2] = m
    spring = k * np.array([[1, 0, -1, 0], [0, 1, 0, -1], [-1, 0, 1, 0], [0, -1, 0, 1.0]])
    return float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(mass, spring)).real)))


def _diverges(model: Any, el: JointElasticity, dt: float, fb: Any = None, n: int = 400) -> bool:
    ref = quintic_reference(HANG, HANG, N=n, dt=dt, duration=n * dt)
    res = simulate(model, np.zeros((n, 2)), dt, HANG, None, fb, ref if fb else None,
                   options=RolloutOptions(effects=Effects(elasticity=el)),
                   on_divergence="flag")  # fmt: skip
    return res.status != "ok" or not bool(np.all(np.abs(res.q) < 1e3))


def test_the_rk4_warning_comes_where_the_undamped_spring_diverges() -> None:
    model, k, b = _model(), 2e5, 0.01
    el = JointElasticity(k, 0.0, b)
    w = _fastest_mode(model, k, b, HANG)
    safe, unsafe = 0.95 * RK4_LIMIT / w, 1.1 * 2 * np.sqrt(2) / w  # RK4: h w < 2 sqrt(2)
    assert elastic_limit_messages(model, el, [HANG], None, safe) == []
    (message,) = elastic_limit_messages(model, el, [HANG], None, unsafe)
    assert f"fastest spring mode w = {w:.4g} rad/s" in message
    assert "lower --dt (or raise the substeps)" in message and "joint 'joint" in message
    assert not _diverges(model, el, safe) and _diverges(model, el, unsafe)
    # substeps divide the step: the same dt with 2 RK4 steps per sample is inside the limit
    assert elastic_limit_messages(model, el, [HANG], None, unsafe, substeps=2) == []


def test_the_pd_warning_comes_where_the_sampled_loop_on_the_motors_diverges() -> None:
    model, dt, b = _model(), 1e-3, 0.02
    el = JointElasticity(2e3, 0.0, b)
    kd_unsafe, kd_safe = 2.3 * b / dt, 1.6 * b / dt  # kd dt / B: 2.3 and 1.6
    for kd, breaks in ((kd_safe, False), (kd_unsafe, True)):
        fb = PDFeedback([50.0, 50.0], [kd_safe, kd])
        messages = elastic_limit_messages(model, el, [HANG], fb.kd, dt)
        assert bool(messages) == breaks == _diverges(model, el, dt, fb), messages
    (message,) = elastic_limit_messages(model, el, [HANG], [kd_safe, kd_unsafe], dt)
    assert message.startswith("elasticity: joint 'joint2': the sampled PD loop on its motor has ")
    assert "= 2.3 >= 2: it diverges; lower --dt, lower kd (--fb-kd, --fb-wn) or raise " in message
    assert "motor_inertia above 0.023 kg m^2" in message
    # a PD loop much faster than the grid is integrated at the RK4 step instead
    assert elastic_limit_messages(model, el, [HANG], [kd_safe, kd_unsafe], dt,
                                  feedback_mode="continuous") == []  # fmt: skip


def test_a_set_up_that_breaks_a_limit_warns_once_and_one_inside_them_is_silent() -> None:
    short = {"horizon": 0.2, "dt": 4e-3, "law": "pd"}
    with pytest.warns(ModelWarning) as seen:
        ILCSetup(effects="elasticity=2e6,motor_inertia=0.05", **short).resolve()  # type: ignore[arg-type]
    assert len(seen) == 1
    assert re.match(r"elasticity: joint 'joint\d': the fastest spring mode", str(seen[0].message))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModelWarning)
        ILCSetup(effects="elasticity=2e3,motor_inertia=0.05", **short).resolve()  # type: ignore[arg-type]


def test_session_simulate_warns_for_elastic_joints_its_grid_cannot_integrate(
    tmp_path: Path,
) -> None:
    from twolink_pin.cli import main

    session = tmp_path / "s"
    assert main(["session", "new", str(session), "--horizon", "0.2", "--dt", "0.004"]) == 0
    with pytest.warns(ModelWarning, match=r"elasticity: joint 'joint\d': the fastest spring mode"):
        main(["session", "simulate", str(session), "--effects", "elasticity=2e6"])
