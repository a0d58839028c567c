"""The positions the aircraft reports: a bias per sortie, a drift, per-photo noise, the trigger delay."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sim.georef import RtkError
from sim.params import Realism


def test_a_sortie_keeps_its_bias_and_the_next_gets_another():
    r = replace(Realism(), rtk_sigma_m=(0.0, 0.0, 0.0), rtk_drift_m_per_sqrt_min=0.0, trigger_delay_s=0.0)
    e = RtkError(r, np.random.default_rng(0))
    e.new_fix()
    a = [e.reported(np.zeros(3), np.zeros(3), t) for t in (0.0, 60.0, 600.0)]
    assert np.allclose(a[0], a[1]) and np.allclose(a[0], a[2]) and np.linalg.norm(a[0]) > 0
    e.new_fix()
    assert not np.allclose(e.reported(np.zeros(3), np.zeros(3), 0.0), a[0])


def test_drift_grows_with_time_and_the_delay_reports_where_the_vehicle_was():
    r = replace(Realism.clean(), rtk_drift_m_per_sqrt_min=0.01)
    spread = []
    for seed in range(200):
        e = RtkError(r, np.random.default_rng(seed))
        e.new_fix()
        e.reported(np.zeros(3), np.zeros(3), 0.0)
        spread.append(e.reported(np.zeros(3), np.zeros(3), 900.0)[2])     # 15 minutes later
    assert np.std(spread) == pytest.approx(0.01 * np.sqrt(15), rel=0.2)
    d = replace(Realism.clean(), trigger_delay_s=0.05)
    e = RtkError(d, np.random.default_rng(0))
    e.new_fix()
    assert e.reported(np.array([1.0, 0, 0]), np.array([2.0, 0, 0]), 0.0) == pytest.approx([0.9, 0, 0])
    assert RtkError(replace(Realism.clean(), rtk_bias_m=(0, 0, 0.05)), np.random.default_rng(0)).bias.tolist() == [0, 0, 0]
    fixed = RtkError(replace(Realism.clean(), rtk_bias_m=(0, 0, 0.05)), np.random.default_rng(0))
    fixed.new_fix()
    assert fixed.reported(np.zeros(3), np.zeros(3), 0.0) == pytest.approx([0, 0, 0.05])


def test_an_uncorrected_lever_arm_reports_the_antenna_turned_with_the_aircraft():
    """The camera 20 cm below and 10 cm ahead of the antenna, not corrected for: the reported position is the
    antenna's, which moves with the heading; corrected (the default), it is the camera's."""
    arm = replace(Realism.clean(), lever_arm_m=(0.1, 0.0, -0.2))
    e = RtkError(arm, np.random.default_rng(0))
    c = np.array([10.0, 20.0, 30.0])
    north = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])      # body x (forward) pointing north
    assert e.reported(c, np.zeros(3), 0.0, np.eye(3)) == pytest.approx(c - [0.1, 0.0, -0.2])
    assert e.reported(c, np.zeros(3), 1.0, north) == pytest.approx(c - [0.0, 0.1, -0.2])
    plain = RtkError(Realism.clean(), np.random.default_rng(0))
    assert plain.reported(c, np.zeros(3), 0.0, north) == pytest.approx(c)
