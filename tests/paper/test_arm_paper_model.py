"""The eq. 8 findings of docs/paper-model.md hold (computed, not typed in)."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import paper
from twolink_pin.paper.model_report import Q_BEST, compare, main


def test_hanging_down_is_the_best_operating_point() -> None:
    c = compare()
    assert abs(c.best_theta1 - Q_BEST[0]) < 1e-9


def test_position_block_is_the_diagonal_gravity_model_with_g_981() -> None:
    c = compare()
    # truncated to the paper's two decimals, every entry equals eq. 8's
    np.testing.assert_array_equal(np.trunc(c.position_model * 100) / 100, paper.A[2:, :2])
    # ... which is not eq. 3: the coupling terms change every entry by > 25 %
    assert np.abs(c.position_full / paper.A[2:, :2] - 1).min() > 0.25
    assert 9.809 < c.g_fit < 9.811
    # with g = 9.8 (the paper's stated value) the diagonal model misses A[2, 0] by 0.11
    assert abs(c.position_model[0, 0] * 9.8 / 9.81 - paper.A[2, 0]) > 0.1


def test_velocity_block_needs_a_dissipative_non_diagonal_damping() -> None:
    c = compare()
    np.testing.assert_array_equal(c.a_pin[2:, 2:], np.zeros((2, 2)))
    sym = (c.damping_fit + c.damping_fit.T) / 2
    assert np.linalg.eigvalsh(sym)[0] > 0.0
    assert c.diag_residual > 0.1  # no diagonal (joint) damping reproduces it


def test_stability_of_both_models() -> None:
    c = compare()
    assert c.eig_paper.real.max() < -0.05  # eq. 8: asymptotically stable
    assert np.abs(c.eig_pin.real).max() < 1e-9  # eq. 3 linearised: undamped oscillator
    np.testing.assert_allclose(np.sort(np.abs(c.eig_pin.imag))[::2], [4.8907, 13.118], rtol=1e-4)


def test_report_prints(capsys: pytest.CaptureFixture[str]) -> None:
    assert main() == 0
    out = capsys.readouterr().out
    assert "truncated to 2 decimals equal: True" in out
