"""Surface realism profiles: what `clean` keeps, what `default` and `hard` change, the sun and its shadows."""

import json

import cv2
import numpy as np
import pytest
import trimesh

from scenes.atlas import make_charts, write_textured
from scenes.shadows import Sunlight
from scenes.surfaces import PROFILES, Sun, get_profile, sun_at
from scenes.texture import MATERIALS, module_tile, paint
from sgpg.errors import InputError


def _ground_and_box():
    ground = trimesh.Trimesh([[-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0]], [[0, 1, 2], [0, 2, 3]])
    box = trimesh.creation.box((5.0, 5.0, 10.0))
    box.apply_translation((0, 0, 5.0))
    return ground, box


def _paint(material, profile, u, v, module=None, seed=0):
    noise = np.random.default_rng(seed).standard_normal(u.shape).astype(np.float32) * 0.3
    out = np.zeros(u.shape + (3,), np.uint8)
    paint(out, noise, material, u, v, True, profile, module)
    return out


def test_clean_profile_paints_as_without_one():
    u, v = np.meshgrid(np.arange(0, 9, 0.03), np.arange(0, 9, 0.03))
    m = MATERIALS["facade_plaster"]
    assert np.array_equal(_paint(m, None, u, v), _paint(m, PROFILES["clean"], u, v, module_tile(np.random.default_rng(1), m.texel_m)))


def test_clean_scene_atlas_is_unchanged_and_unlit(tmp_path):
    ground, box = _ground_and_box()
    meshes = [(ground, MATERIALS["grass"]), (box, MATERIALS["facade_plaster"])]
    write_textured(meshes, tmp_path / "a", seed=3, atlas_px=1024)
    write_textured(meshes, tmp_path / "b", seed=3, atlas_px=1024, profile=None, sunlight=None)
    a = cv2.imread(str(tmp_path / "a/gt_parts/part_00.png"))
    b = cv2.imread(str(tmp_path / "b/gt_parts/part_00.png"))
    assert np.array_equal(a, b)
    lit = tmp_path / "c"
    sun = Sun("2023-05-15T02:00:00+00:00", 45.0, 90.0)
    write_textured(meshes, lit, 3, 1024, profile=PROFILES["default"],
                   sunlight=Sunlight([ground, box], sun, PROFILES["default"]))
    c = cv2.imread(str(lit / "gt_parts/part_00.png"))
    assert not np.array_equal(a, c)
    # the lit part tells the renderer that every face points up (its own light then shades them alike)
    assert "vn 0 0 1" in (lit / "gt_parts/part_00.obj").read_text()
    assert "vn" not in (tmp_path / "a/gt_parts/part_00.obj").read_text()
    assert "vn" not in (lit / "gt_mesh.obj").read_text()


def test_painted_walls_are_plain_and_windows_repeat():
    u, v = np.meshgrid(np.arange(0, 12, 0.03), np.arange(0, 9.6, 0.03))
    m = MATERIALS["facade_plaster"]
    module = module_tile(np.random.default_rng(1), m.texel_m)
    wall = (np.mod(u, 3.0) < 0.6) & (v > 0.5)                 # between the windows
    clean = _paint(m, None, u, v).astype(float)
    default = _paint(m, PROFILES["default"], u, v, module).astype(float)
    assert default[wall].mean(axis=1).std() < 0.5 * clean[wall].mean(axis=1).std()
    # the same place in the next module: identical in `default` inside the window, different in `clean`
    i, j = np.nonzero((np.abs(np.mod(u, 3.0) - 1.5) < 0.5) & (np.abs(np.mod(v, 3.2) - 1.6) < 0.5) & (u < 6) & (v < 6.4))
    step = int(round(3.0 / 0.03))
    assert np.abs(default[i, j] - default[i, j + step]).max() <= 1
    assert np.abs(clean[i, j] - clean[i, j + step]).mean() > 2
    hard = _paint(m, PROFILES["hard"], u, v, module).astype(float)
    assert np.abs(hard[i, j] - hard[i, j + step]).max() <= 1
    k, l = np.nonzero(wall & (u < 6))
    assert np.abs(hard[k, l] - hard[k, l + step]).max() <= 1      # `hard`: the wall between repeats too


def test_a_box_casts_its_shadow_on_the_ground():
    """Sun 45 deg high in the east: a 5 x 5 x 10 m box darkens its footprint and 10 m of ground to its west."""
    ground, box = _ground_and_box()
    sun = Sun("t", 45.0, 90.0)
    light = Sunlight([ground, box], sun, PROFILES["default"])
    chart = make_charts(ground, MATERIALS["grass"].__class__((0, 0, 0), 0.1), 1024)[0]
    from scenes.atlas import _chart_grid

    u, v = _chart_grid(chart)
    lit = light(chart, u, v)
    inside = (np.abs(u) < 19.5) & (np.abs(v) < 19.5)
    dark = (lit < 0.6) & inside
    area = dark.sum() * 0.1 ** 2
    assert 75 * 0.93 < area < 75 * 1.07
    assert float(u[dark].mean()) == pytest.approx(-5.0, abs=0.3)    # centred 5 m west of the box's centre
    assert np.median(lit[inside & ~dark]) == pytest.approx(1.0, abs=0.02)
    assert np.median(lit[dark]) == pytest.approx(PROFILES["default"].ambient, abs=0.02)


def test_a_box_turned_inside_out_casts_the_same_shadow():
    """A mesh's winding is not trusted: the sun's side of each texel is found from the sun."""
    from scenes.atlas import _chart_grid

    ground, box = _ground_and_box()
    inverted = box.copy()
    inverted.invert()
    sun = Sun("t", 45.0, 90.0)
    chart = make_charts(ground, MATERIALS["grass"].__class__((0, 0, 0), 0.1), 1024)[0]
    u, v = _chart_grid(chart)
    right = Sunlight([ground, box], sun, PROFILES["default"])(chart, u, v)
    wrong = Sunlight([ground, inverted], sun, PROFILES["default"])(chart, u, v)
    assert np.array_equal(right, wrong)
    east = [c for c in make_charts(inverted, MATERIALS["facade_plaster"], 1024) if c.axis == 0]
    lights = sorted(float(np.median(Sunlight([ground, inverted], sun, PROFILES["default"])(c, *_chart_grid(c))))
                    for c in east)
    assert lights[1] > 2.5 * lights[0]       # the sunlit east wall, then the west one in its own shadow


def test_walls_facing_the_sun_are_brighter_than_those_facing_away():
    ground, box = _ground_and_box()
    sun = Sun("t", 30.0, 90.0)
    light = Sunlight([ground, box], sun, PROFILES["default"])
    charts = {c.axis * 2 + int(c.vertices[:, c.axis].mean() < 0): c
              for c in make_charts(box, MATERIALS["facade_plaster"], 1024)}
    from scenes.atlas import _chart_grid

    east, west = charts[0], charts[1]
    assert np.median(light(east, *_chart_grid(east))) > 2.5 * np.median(light(west, *_chart_grid(west)))


def test_sun_position_and_bad_times():
    noon = sun_at((47.3769, 8.5417, 410.0), "2023-06-21T12:00")      # local mean solar time
    assert noon.elevation_deg == pytest.approx(90 - 47.3769 + 23.44, abs=0.6)
    assert noon.azimuth_deg == pytest.approx(180.0, abs=3.0)
    morning = sun_at((47.3769, 8.5417, 410.0), "2023-06-21T09:00:00+02:00")
    assert 70 < morning.azimuth_deg < 110 and morning.direction[0] > 0.5        # June, 9 h summer time: east
    with pytest.raises(InputError, match="ISO 8601"):
        sun_at((47.0, 8.0, 0.0), "June 21st")
    with pytest.raises(InputError, match="below"):
        sun_at((47.0, 8.0, 0.0), "2023-06-21T23:00")
    with pytest.raises(InputError, match="origin"):
        sun_at(None, "2023-06-21T12:00")
    with pytest.raises(InputError, match="unknown surface profile"):
        get_profile("sunny")


def test_scene_records_its_surfaces(tmp_path):
    from scenes.build import write_scene
    from scenes.catalog import get_spec

    write_scene(get_spec("mini", 0), tmp_path / "s", surfaces="hard", sun_time="2023-05-15T15:00")
    doc = json.loads((tmp_path / "s/scene.json").read_text())["surfaces"]
    assert doc["profile"] == "hard" and doc["sun"]["azimuth_deg"] > 180          # afternoon: the sun in the west
    assert 0.02 < doc["unlit_texels"] < 0.6


def test_paint_contrast_replaces_the_profiles_and_is_recorded(tmp_path):
    from dataclasses import replace

    from scenes.build import _surfaces
    from scenes.catalog import get_spec
    from scenes.config import SceneConfig

    u, v = np.meshgrid(np.arange(0, 12, 0.03), np.arange(0, 9.6, 0.03))
    m = MATERIALS["facade_plaster"]
    module = module_tile(np.random.default_rng(1), m.texel_m)
    wall = (np.mod(u, 3.0) < 0.6) & (v > 0.5)
    spread = {c: _paint(m, replace(PROFILES["default"], paint_contrast=c), u, v, module).astype(float)[wall]
              .mean(axis=1).std() for c in (0.3, 0.9)}
    assert spread[0.9] > 2 * spread[0.3]
    spec = get_spec("mini", 0)
    profile, _, doc = _surfaces(spec, [], "default", "2023-05-15T10:30", 0.7)
    assert profile.paint_contrast == 0.7 and profile.module_windows and doc["paint_contrast"] == 0.7
    assert _surfaces(spec, [], "default", "2023-05-15T10:30")[2]["paint_contrast"] == 0.3
    with pytest.raises(InputError, match="clean has none"):
        _surfaces(spec, [], "clean", "2023-05-15T10:30", 0.7)
    with pytest.raises(InputError, match="0..1"):
        SceneConfig(paint_contrast=1.5)
