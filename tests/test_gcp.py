"""Ground control points (sim.gcp): laid on open ground, surveyed and marked where the photographs see them."""

from types import SimpleNamespace

import numpy as np
import pytest
from shapely.geometry import Polygon

from sgpg.errors import InputError
from sgpg.geometry.camera import get_camera
from sgpg.geometry.orientation import cam_from_world
from sim.gcp import GcpConfig, _pixels, lay_targets, marks


@pytest.fixture(scope="module")
def world(mini_scene):
    from sim.world import World

    w = World(mini_scene, egl=False)
    yield w
    w.close()


def _footprints(world):
    return [o["footprint"] for o in world.scene.raw["objects"]]


def test_targets_lie_on_open_ground_spread_over_the_site(world):
    cfg = GcpConfig(count=5)
    area = np.array([[-20.0, -20.0], [20.0, 20.0]])
    t = lay_targets(world, area, 0.0, 30.0, cfg, _footprints(world))
    assert t.shape == (5, 3) and np.allclose(t[:, 2], 0.0, atol=0.05)
    for f in _footprints(world):                        # none under or beside a building or the tree
        assert all(Polygon(f).distance(Polygon([(x - 0.01, y), (x + 0.01, y), (x, y + 0.01)])) >= cfg.clear_m - 0.01
                   for x, y in t[:, :2])
    d = np.linalg.norm(t[:, None, :2] - t[None, :, :2], axis=2)
    assert d[np.triu_indices(5, 1)].min() > 12.0         # spread: corners and middle of a 36 m square
    assert lay_targets(world, area, 0.0, 30.0, cfg, _footprints(world)).tolist() == t.tolist()   # deterministic
    with pytest.raises(InputError, match="open ground"):
        lay_targets(world, np.array([[-10.0, 0.0], [0.0, 7.0]]), 0.0, 30.0, GcpConfig(count=3), _footprints(world))
    with pytest.raises(InputError, match="at least 3"):
        GcpConfig(count=2)


def _capture(C, yaw, pitch):
    return SimpleNamespace(image="images/0000.png", position_actual=np.array(C, float),
                           cam_from_world=cam_from_world(np.array(C, float), np.radians(yaw), np.radians(pitch)))


def test_a_target_is_marked_where_the_camera_sees_it_and_not_behind_a_building(world):
    cam = get_camera("p4rtk_sim")
    target = np.array([[-5.0, -10.0, 0.0]])            # south of the block (x -11..1, y -1..8)
    rng = np.random.default_rng(0)
    above = marks(world, [_capture([-5.0, -10.0, 30.0], 0.0, -90.0)], cam, None, target, GcpConfig(3), rng)
    assert len(above) == 1 and np.allclose(above[0]["uv"], [cam.cx, cam.cy], atol=2.5)     # 0.5 px marking noise
    # from the north, low, looking south across the 9 m block: the block hides it
    north = _capture([-5.0, 14.0, 5.0], 180.0, -10.0)
    uv, z = _pixels(north.cam_from_world, target, cam, None)
    assert z[0] > 0 and 0 < uv[0, 0] < cam.width and 0 < uv[0, 1] < cam.height         # in the frame
    assert marks(world, [north], cam, None, target, GcpConfig(3), rng) == []
    # out of the frame: nothing
    away = marks(world, [_capture([-5.0, -10.0, 30.0], 0.0, 0.0)], cam, None, target, GcpConfig(3), rng)
    assert away == []


def test_a_correction_too_large_for_the_positions_is_refused():
    """A fitted similarity that rescales by 2%, turns by 2 deg or moves the model 3 m is a marking error, not the
    RTK's: georegister keeps the aligned model (eval.reconstruction.gcp._implausible says why)."""
    import pycolmap

    from eval.reconstruction.gcp import _implausible

    model = np.array([[0.0, 0.0, 0.0], [30.0, 0.0, 0.0], [0.0, 30.0, 0.0]])
    turn = lambda deg: pycolmap.Rotation3d(np.array([0.0, 0.0, np.sin(np.radians(deg) / 2), np.cos(np.radians(deg) / 2)]))  # noqa: E731
    ok = pycolmap.Sim3d(1.001, turn(0.1), np.array([0.05, -0.02, 0.1]))
    assert _implausible(ok, model) is None
    assert "scale" in _implausible(pycolmap.Sim3d(1.02, turn(0.0), np.zeros(3)), model)
    assert "rotation" in _implausible(pycolmap.Sim3d(1.0, turn(2.0), np.zeros(3)), model)
    assert "m" in _implausible(pycolmap.Sim3d(1.0, turn(0.0), np.array([3.0, 0.0, 0.0])), model)


def test_a_damaged_ground_control_file_is_one_clear_error(tmp_path):
    from eval.reconstruction.gcp import read_gcps

    p = tmp_path / "gcp.json"
    p.write_text('{"points": [{"surveyed": [0, 0]}], "marks": []}')
    with pytest.raises(InputError, match="malformed"):
        read_gcps(p)
    p.write_text('{"points": [')
    with pytest.raises(InputError, match="not a ground-control file"):
        read_gcps(p)
