import math

import numpy as np
import pytest

from sgpg.errors import InputError
from sgpg.geometry.camera import PRESETS, Camera, get_camera


def test_p4rtk_hand_computed():
    cam = get_camera("p4rtk")
    # f = 8.8 mm / 2.4 um = 3666.67 px
    assert cam.fx == pytest.approx(8.8e-3 / 2.4e-6)
    assert (cam.cx, cam.cy) == (2432.0, 1824.0)
    # GSD at 100 m: 100 / 3666.67 = 2.7273 cm/px
    assert cam.gsd_at(100.0) == pytest.approx(0.0272727, rel=1e-5)
    assert cam.distance_for_gsd(0.02) == pytest.approx(73.3333, rel=1e-5)
    # HFOV = 2 atan(11.674 mm / 2 / 8.8 mm) = 67.110 deg; VFOV = 2 atan(8.755 / 2 / 8.8) = 52.897 deg
    assert math.degrees(cam.hfov) == pytest.approx(67.1105, abs=1e-3)
    assert math.degrees(cam.vfov) == pytest.approx(52.8965, abs=1e-3)
    w, h = cam.footprint(100.0)
    assert (w, h) == pytest.approx((132.655, 99.491), abs=1e-3)


def test_gsd_distance_roundtrip():
    cam = get_camera("m300_p1_35")
    for gsd in (0.005, 0.01, 0.03):
        assert cam.gsd_at(cam.distance_for_gsd(gsd)) == pytest.approx(gsd)


@pytest.mark.parametrize("name", [n for n in PRESETS if not n.endswith("_sim")])
def test_sim_variant_keeps_fov(name):
    full, sim = PRESETS[name], PRESETS[f"{name}_sim"]
    assert 950 <= sim.width <= 1100
    assert sim.hfov == pytest.approx(full.hfov, abs=1e-9)
    assert sim.vfov == pytest.approx(full.vfov, abs=2e-3)
    # same distance gives GSD scaled by the resolution factor
    assert sim.gsd_at(10.0) * sim.width == pytest.approx(full.gsd_at(10.0) * full.width, rel=1e-9)


def test_scaled_and_K():
    cam = Camera.from_sensor(1000, 800, 10.0, 5.0)
    half = cam.scaled(0.5)
    assert (half.width, half.height) == (500, 400)
    assert half.fx == pytest.approx(1000.0)
    np.testing.assert_allclose(half.K, [[1000, 0, 250], [0, 1000, 200], [0, 0, 1]])
    assert Camera.from_dict(cam.to_dict()) == cam


@pytest.mark.parametrize("kwargs", [
    dict(width=0, height=10, focal_mm=8.8, pixel_um=2.4),
    dict(width=100, height=-1, focal_mm=8.8, pixel_um=2.4),
    dict(width=100, height=100, focal_mm=0.0, pixel_um=2.4),
    dict(width=100, height=100, focal_mm=-5, pixel_um=2.4),
    dict(width=100, height=100, focal_mm=8.8, pixel_um=0),
    dict(width=100, height=100, focal_mm=float("nan"), pixel_um=2.4),
])
def test_bad_sensor_parameters(kwargs):
    with pytest.raises(InputError, match="camera"):
        Camera.from_sensor(**kwargs)


def test_bad_requests():
    cam = get_camera("p4rtk_sim")
    with pytest.raises(InputError, match="GSD"):
        cam.distance_for_gsd(0)
    with pytest.raises(InputError, match="unknown camera preset 'nope'"):
        get_camera("nope")
    with pytest.raises(InputError, match="principal point"):
        Camera(100, 100, 50, 50, 150, 50)
