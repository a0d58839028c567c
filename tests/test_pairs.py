import numpy as np
import pytest

from eval.reconstruction.pairs import footprint_pairs, spatial_pairs, write_pairs


def test_spatial_pairs_take_the_nearest_centres_within_reach():
    centres = np.array([[0.0, 0, 0], [1, 0, 0], [2.5, 0, 0], [100, 0, 0]])
    assert spatial_pairs(centres, k=1, max_distance=10) == {(0, 1), (1, 2)}
    assert spatial_pairs(centres, k=3, max_distance=10) == {(0, 1), (0, 2), (1, 2)}
    assert spatial_pairs(centres[:1], k=3, max_distance=10) == set()


def test_footprint_pairs_join_views_of_the_same_surface_not_their_neighbours():
    # 0 and 1: low views 40 m apart looking north at the same wall; 2: beside 0, looking south at another;
    # 3: looking north at a wall 200 m east
    centres = np.array([[0.0, 0, 3], [40, 0, 3], [2, 0, 3], [200, 0, 3]])
    targets = np.array([[15.0, 40, 3], [25, 40, 3], [2, -40, 3], [200, 40, 3]])
    yaw = np.degrees(np.arctan2(targets[:, 0] - centres[:, 0], targets[:, 1] - centres[:, 1]))   # clockwise from north
    pitch = np.zeros(4)
    half_fov = np.radians(30)
    assert footprint_pairs(centres, yaw, pitch, targets, half_fov, k=5, max_axis_angle_deg=60) == {(0, 1)}
    # the nearest centre of 0 is 2, which sees nothing of what 0 sees: spatial pairing alone takes it
    assert (0, 2) in spatial_pairs(centres, k=1, max_distance=50)
    # an axis limit under the 41 deg between the two views drops the pair
    assert footprint_pairs(centres, yaw, pitch, targets, half_fov, k=5, max_axis_angle_deg=20) == set()


def test_write_pairs_names_each_pair_once(tmp_path):
    write_pairs(tmp_path / "p.txt", ["a.png", "b.png", "c.png"], {(1, 2), (0, 1)})
    assert (tmp_path / "p.txt").read_text() == "a.png b.png\nb.png c.png\n"


@pytest.mark.parametrize("ratio", [1.0, 0.5, 11.0])
def test_a_bad_global_adjustment_ratio_is_one_line_and_exit_2(tmp_path, capsys, ratio):
    from eval.cli import main

    rc = main(["-q", "reconstruct", "--run", str(tmp_path / "run"), "--set", f"reconstruct.sfm.ba_global_ratio={ratio}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == [f"sgpg: error: ba_global_ratio must be in (1, 10], got {float(ratio)}"]


@pytest.mark.parametrize("command,setting,message", [
    ("reconstruct", "reconstruct.dense.max_gsd_m=-0.01", "dense.max_gsd_m must be in [0, 1] m, got -0.01"),
    ("fly", "flight.timestep_s=0.05", "flight.timestep_s must be in [0.001, 0.02] s"),
    ("reconstruct", "reconstruct.sfm.mapper=glomap", "--set: reconstruct.sfm.mapper must be one of incremental, global"),
    ("reconstruct", "reconstruct.sfm.pairing=all", "--set: reconstruct.sfm.pairing must be one of spatial, footprint"),
    ("reconstruct", "reconstruct.sfm.global_tracks_per_view=-5", "global_tracks_per_view must be 0 (all) or more, got -5"),
    ("reconstruct", "reconstruct.dense.reference_cover=-1", "dense.reference_cover must be 0 (all) or more, got -1"),
    ("reconstruct", "reconstruct.dense.reference_cell_gsd=0", "dense.reference_cell_gsd must be above 0, got 0.0"),
])
def test_a_bad_stereo_scale_or_flight_step_is_one_line_and_exit_2(tmp_path, capsys, command, setting, message):
    from eval.cli import main

    rc = main(["-q", command, "--run", str(tmp_path / "run"), "--set", setting])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith(f"sgpg: error: {message}")


@pytest.mark.parametrize("pairing,want", [("plan", {"a.png b.png", "a.png c.png", "b.png c.png"}),
                                           ("footprint", {"a.png b.png"})])
def test_plan_pairing_adds_the_nearest_centres_and_footprint_pairing_does_not(tmp_path, pairing, want):
    from eval.reconstruction.sfm import SfMConfig, _plan_pairs
    from sgpg.contract.records import CaptureRecord
    from sgpg.geometry.camera import get_camera

    # as above: a and b see one wall from 40 m apart, c sits beside a and looks the other way
    centres = [[0.0, 0, 3], [40, 0, 3], [2, 0, 3]]
    targets = {0: np.array([15.0, 40, 3]), 1: np.array([25.0, 40, 3]), 2: np.array([2.0, -40, 3])}
    caps = []
    for k, (name, c) in enumerate(zip("abc", centres)):
        d = targets[k] - c
        yaw = float(np.degrees(np.arctan2(d[0], d[1])))
        caps.append(CaptureRecord(f"images/{name}.png", k, np.array(c), np.array(c), np.array(c), np.eye(3, 4), yaw,
                                  0.0, float(k), 0.0))
    cfg = SfMConfig(pairing=pairing, max_neighbours=2, max_pair_distance_m=50.0)
    path = _plan_pairs(tmp_path / "pairs.txt", caps, get_camera("p4rtk_sim"), cfg, targets)
    assert set(path.read_text().splitlines()) == want
