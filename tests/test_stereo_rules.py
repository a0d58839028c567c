"""One set of stereo pair rules (sgpg.reconstructability.pairs) for the planners and the dense stage."""

import numpy as np
import pytest

from eval.reconstruction.dense import DenseConfig
from sgpg.geometry.orientation import yaw_pitch_of
from sgpg.planners.partners import partner_matrix
from sgpg.planners.reverse_pass import PruneConfig
from sgpg.primitives.viewpoints import Viewpoints
from sgpg.reconstructability.heuristic import ViewTable
from sgpg.reconstructability.pairs import DENSE_MAX_FORWARD, PairRules, parallax_deg, stereo_pair


def test_the_planners_and_the_dense_stage_judge_by_the_same_rules():
    dense, planners = DenseConfig().pairs, PruneConfig().pairs
    assert (dense.min_parallax_deg, dense.max_parallax_deg, dense.max_axis_angle_deg) == \
        (planners.min_parallax_deg, planners.max_parallax_deg, planners.max_axis_angle_deg)
    assert dense.max_forward == DENSE_MAX_FORWARD and planners.max_forward == 1.0     # the one stated difference
    # a user's setting reaches the rules of the stage it is set on
    assert DenseConfig(min_parallax_deg=6.0).pairs.min_parallax_deg == 6.0
    assert PruneConfig(max_forward=0.4).pairs == dense


def _ring(angles_deg, radius=20.0):
    """Views on a horizontal circle about the origin, looking at it."""
    a = np.radians(angles_deg)
    pos = np.c_[radius * np.sin(a), -radius * np.cos(a), np.zeros(len(a))]
    axes = -pos / np.linalg.norm(pos, axis=1, keepdims=True)
    return pos, axes


@pytest.mark.parametrize("turn, expect", [(2.0, False), (10.0, True), (30.0, True), (50.0, False)])
def test_parallax_and_axis_limits(turn, expect):
    pos, axes = _ring([0.0, turn])
    assert parallax_deg(np.zeros(3), pos[0], pos[1]) == pytest.approx(turn)
    assert bool(stereo_pair(np.zeros(3), pos[0], axes[0], pos[1], axes[1], PairRules())) is expect


def test_the_forward_rule_refuses_a_baseline_along_the_optical_axis():
    centre, axis = np.array([0.0, -20.0, 0.0]), np.array([0.0, 1.0, 0.0])
    ahead = np.array([1.5, -12.0, 0.0])               # 8 m forward, 1.5 m aside: parallax about 7 deg
    assert not stereo_pair(np.zeros(3), centre, axis, ahead, axis, PairRules())
    assert stereo_pair(np.zeros(3), centre, axis, ahead, axis, PairRules(max_forward=1.0))


def test_sgpg_shares_partner_test_is_the_rules_function():
    """partner_matrix (the planners' call site) says what stereo_pair (the dense stage's) says, view by view."""
    rng = np.random.default_rng(3)
    pos, _ = _ring(rng.uniform(-60, 60, 12))
    pos[:, 2] += rng.uniform(-4, 4, 12)
    target = np.zeros((12, 3))
    yaw, pitch = yaw_pitch_of(target - pos)
    vp = Viewpoints(pos, yaw, pitch, target, np.tile([0.0, -1.0, 0.0], (12, 1)), np.zeros(12, int),
                    np.zeros(12, int), np.zeros(12, int), np.zeros(12, bool))
    table = ViewTable(np.arange(12)[None, :], np.zeros((1, 12, 3)), np.ones((1, 12)), np.ones((1, 12)))
    for rules in (PairRules(), PairRules(max_forward=1.0), PairRules(6.0, 20.0, 25.0, 0.6)):
        cfg = PruneConfig(min_parallax_deg=rules.min_parallax_deg, max_parallax_deg=rules.max_parallax_deg,
                          max_axis_angle_deg=rules.max_axis_angle_deg, max_forward=rules.max_forward)
        m = partner_matrix(table, vp, vp, cfg)
        axes = vp.directions
        want = np.array([[bool(stereo_pair(target[v], pos[v], axes[v], pos[c], axes[c], rules)) for v in range(12)]
                         for c in range(12)])
        assert (m == want).all() and m.any() and not m.all()
