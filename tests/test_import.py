"""Importing real sites: CityJSON blocks, meshes in projected grids, the ground, georeferencing, bad input."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

from eval.cli import main
from scenes.config import SceneConfig
from scenes.importer import spec_from_file
from tests.sites import courtyard_blocks, lone_building_mm, rect, write_cityjson

LV95 = (2_600_000.0, 1_200_000.0)           # a Swiss LV95 (EPSG:2056) origin for the fixtures


def _cfg(path, **kw):
    return replace(SceneConfig(), source=str(path), **kw)


def _err(capsys) -> str:
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    lines = [l for l in cap.err.strip().splitlines() if not l.startswith("sgpg: WARNING")]   # warnings may precede it
    assert len(lines) == 1, cap.err
    return lines[0]


def _three_blocks(tmp_path, base=431.0, **kw):
    blocks = [{"id": "a", "footprint": rect(0, 0, 12, 10), "base": base, "height": 9.0},
              {"id": "b", "footprint": rect(20, 0, 30, 14), "base": base, "height": 15.0},
              {"id": "c", "footprint": rect(0, 20, 14, 32), "base": base, "height": 27.0}]
    return write_cityjson(tmp_path / "blocks.city.json", blocks, origin=LV95, **kw)


def test_building_only_block_gets_its_ground_from_ground_surfaces(tmp_path):
    spec = spec_from_file(_three_blocks(tmp_path), _cfg(tmp_path / "blocks.city.json"))
    assert json.dumps(47.123456789012) == "47.123456789012"   # reading CityJSON leaves the json encoder alone
    info = spec.import_info
    assert info["ground"]["method"].startswith("the buildings'") and info["ground"]["z_source"] == pytest.approx(431.0)
    assert info["terrain"]["added"] and info["source_crs"].endswith("2056")
    heights = sorted(round(o.z_max, 1) for o in spec.objects[1:])
    assert heights == [9.0, 15.0, 27.0]                      # not 3.7 m: the ground is not a roof
    materials = {m for _, m in spec.objects[0].parts}
    assert {"facade_plaster", "roof_flat", "grass"} <= materials     # semantics pick the textures


def test_building_only_block_without_ground_surfaces_uses_building_bases(tmp_path):
    path = _three_blocks(tmp_path, ground_surfaces=False)
    spec = spec_from_file(path, _cfg(path))
    assert spec.import_info["ground"]["method"].startswith("the lowest vertices of 3")
    assert max(o.z_max for o in spec.objects[1:]) == pytest.approx(27.0, abs=0.05)


def test_a_single_block_without_ground_is_refused_and_ground_z_overrides(tmp_path, capsys):
    path = write_cityjson(tmp_path / "one.city.json", [{"id": "x", "footprint": rect(0, 0, 10, 10), "base": 400.0,
                                                        "height": 20.0}], ground_surfaces=False, origin=LV95)
    assert main(["-q", "scene", "--from-mesh", str(path), "--out", str(tmp_path / "s")]) == 2
    assert "--ground-z" in _err(capsys) and not (tmp_path / "s").exists()
    assert main(["-q", "scene", "--from-mesh", str(path), "--ground-z", "400", "--out", str(tmp_path / "s")]) == 0
    meta = json.loads((tmp_path / "s" / "scene.json").read_text())
    assert meta["import"]["ground"]["method"] == "given (--ground-z)"
    assert max(o["z_max"] for o in meta["objects"] if o["in_2p5d"]) == pytest.approx(20.0, abs=0.05)


def test_lone_building_in_millimetres(tmp_path, capsys):
    path = lone_building_mm(tmp_path / "lone.ply")
    args = ["-q", "scene", "--from-mesh", str(path), "--units", "mm", "--out", str(tmp_path / "s")]
    assert main(args) == 2
    assert "--ground-z" in _err(capsys)
    assert main(args + ["--ground-z", "0", "--origin", "47.0,8.0,400"]) == 0
    meta = json.loads((tmp_path / "s" / "scene.json").read_text())
    objs = [o for o in meta["objects"] if o["in_2p5d"]]
    assert len(objs) == 1 and objs[0]["z_max"] == pytest.approx(27.0, abs=0.05)   # was: its roof taken as ground


def test_courtyard_block_of_joined_row_houses(tmp_path):
    path = write_cityjson(tmp_path / "court.city.json", courtyard_blocks(), origin=LV95)
    spec = spec_from_file(path, _cfg(path))
    objs = spec.objects[1:]
    assert len(objs) == 1                                        # one joined block
    assert objs[0].z_max == pytest.approx(27.0, abs=0.05)
    fp = objs[0].footprint
    assert fp.area == pytest.approx(40 * 40 - 20 * 20, rel=0.15)                     # the courtyard stays open
    assert len(fp.interiors) == 1


def test_mesh_with_terrain_uses_it(tmp_path):
    ground = trimesh.Trimesh([[-30, -30, 120], [30, -30, 120], [30, 30, 120], [-30, 30, 120]], [[0, 1, 2], [0, 2, 3]])
    house = trimesh.creation.box((10, 8, 6))
    house.apply_translation((0, 0, 123))
    path = tmp_path / "site.obj"
    trimesh.util.concatenate([ground, house]).export(path)
    spec = spec_from_file(path, _cfg(path))
    assert spec.import_info["ground"]["method"].startswith("the mesh's terrain")
    assert spec.import_info["terrain"]["added"] is False
    assert [round(o.z_max, 2) for o in spec.objects[1:]] == [6.0]


def test_cityjson_v10_with_urn_crs(tmp_path):
    path = _three_blocks(tmp_path, version="1.0")
    doc = json.loads(path.read_text())
    doc["metadata"]["referenceSystem"] = "urn:ogc:def:crs:EPSG::2056"
    for o in doc["CityObjects"].values():
        o["geometry"][0]["lod"] = 2
    path.write_text(json.dumps(doc))
    spec = spec_from_file(path, _cfg(path))
    assert "CityJSON 1.0" in spec.import_info["notes"][0] and len(spec.objects) == 4


def test_bbox_and_lod(tmp_path, capsys):
    path = _three_blocks(tmp_path)
    box = (LV95[0] - 1, LV95[1] - 1, LV95[0] + 15, LV95[1] + 12)
    alone = spec_from_file(path, _cfg(path, bbox=box, reach_m=0.0))
    assert [round(o.z_max) for o in alone.objects[1:]] == [9]
    spec = spec_from_file(path, _cfg(path, bbox=box))              # the other two blocks are near: obstacles
    assert [round(o.z_max) for o in spec.objects[1:]] == [9, 15, 27]
    assert spec.import_info["bbox"]["obstacles"] == 2
    lo, hi = np.array(spec.area["targets"]["min"]), np.array(spec.area["targets"]["max"])
    assert np.allclose(hi - lo, [16, 13], atol=0.05)                  # the box (the block lies inside it)
    ring = np.array(spec.area["imported"])
    assert np.allclose(ring.max(axis=0) - ring.min(axis=0), [216, 213], atol=0.5)
    assert main(["-q", "scene", "--from-mesh", str(path), "--bbox", "0,0,10,10", "--out", str(tmp_path / "s")]) == 2
    line = _err(capsys)
    assert "no city objects in --bbox" in line and "spans 2600000" in line
    assert main(["-q", "scene", "--from-mesh", str(path), "--lod", "3", "--out", str(tmp_path / "s")]) == 2
    assert "LoDs present" in _err(capsys)


@pytest.mark.slow
def test_lat_lon_agree_with_pyproj_500_m_out(tmp_path):
    """A point of the site 500 m from the origin, imported (source CRS -> ENU, written to the scene
    folder) and exported (ENU -> WGS84 at the origin scene.json records), lands within 2 cm of
    pyproj's direct transform of the same source point."""
    from pyproj import Transformer

    from sgpg.contract.records import SceneRecord
    from sgpg.mission.geodesy import enu_to_geodetic

    for crs, origin in (("EPSG:2056", LV95), ("EPSG:28992", (155_000.0, 463_000.0)), ("EPSG:32632", (500_000.0, 5_200_000.0))):
        blocks = [{"id": "near", "footprint": rect(-5, -5, 5, 5), "height": 10.0},
                  {"id": "far", "footprint": rect(495, 0, 505, 10), "height": 10.0},
                  {"id": "far2", "footprint": rect(-505, -10, -495, 0), "height": 10.0}]
        path = write_cityjson(tmp_path / f"{crs[5:]}.city.json", blocks, crs=crs, origin=origin)
        scene = tmp_path / f"scene_{crs[5:]}"
        assert main(["-q", "scene", "--from-mesh", str(path), "--out", str(scene), "--atlas-px", "256"]) == 0
        rec = SceneRecord.from_folder(scene)
        verts = trimesh.load(rec.gt_path(scene), force="mesh", process=False).vertices
        roof = verts[np.abs(verts[:, 2] - 10.0) < 0.05]
        corner = roof[np.argmax(roof[:, 0] + roof[:, 1])]             # the far block's north-east roof corner
        assert 490 < np.hypot(*corner[:2]) < 520
        lat, lon, _ = enu_to_geodetic(corner[None], rec.origin)[0]
        lon_ref, lat_ref = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(origin[0] + 505,
                                                                                            origin[1] + 10)
        err = np.hypot((lat - lat_ref) * 111_320.0, (lon - lon_ref) * 111_320.0 * np.cos(np.radians(lat)))
        assert err < 0.02, (crs, err)


def test_projected_mesh_needs_its_crs(tmp_path, capsys):
    house = trimesh.creation.box((10, 8, 6))
    house.apply_translation((2_600_000.0, 1_200_000.0, 400.0))
    ground = trimesh.Trimesh([[-30, -30, 397], [30, -30, 397], [30, 30, 397], [-30, 30, 397]], [[0, 1, 2], [0, 2, 3]])
    ground.apply_translation((2_600_000.0, 1_200_000.0, 0))
    path = tmp_path / "lv95.obj"
    trimesh.util.concatenate([ground, house]).export(path)
    spec = spec_from_file(path, _cfg(path, crs="EPSG:2056"))
    assert spec.import_info["source_crs"] == "EPSG:2056" and spec.origin[0] == pytest.approx(46.95, abs=0.02)
    for crs, expect in (("EPSG:999999", "unknown coordinate reference system"), ("EPSG:4326", "geographic")):
        assert main(["-q", "scene", "--from-mesh", str(path), "--crs", crs, "--out", str(tmp_path / "s")]) == 2
        assert expect in _err(capsys)


def test_float32_ply_at_utm_coordinates_is_flagged(tmp_path, caplog):
    house = trimesh.creation.box((10, 8, 6))
    house.apply_translation((500_000.0, 5_200_000.0, 3.0))
    ground = trimesh.Trimesh([[-30, -30, 0], [30, -30, 0], [30, 30, 0], [-30, 30, 0]], [[0, 1, 2], [0, 2, 3]])
    ground.apply_translation((500_000.0, 5_200_000.0, 0))
    path = tmp_path / "utm.ply"
    trimesh.util.concatenate([ground, house]).export(path)          # trimesh writes float32 vertices
    assert b"property float x" in path.read_bytes()[:400]
    spec = spec_from_file(path, _cfg(path, crs="EPSG:32632"))
    assert any("quantised in steps of" in n for n in spec.import_info["notes"])
    assert "float32" in caplog.text


def test_obj_with_guid_names_in_braces_imports(tmp_path):
    (tmp_path / "g.mtl").write_text("newmtl {C9D4A5CF-094A-47DA-97E4-4A3BFD75D3AE}\nKd 0.8 0.2 0.2\n")
    v = "\n".join(f"v {x} {y} {z}" for x, y, z in [(-20, -20, 0), (20, -20, 0), (20, 20, 0), (-20, 20, 0),
                                                      (0, 0, 0), (5, 0, 0), (5, 5, 0), (0, 5, 0),
                                                      (0, 0, 6), (5, 0, 6), (5, 5, 6), (0, 5, 6)])
    f = "f 1 2 3\nf 1 3 4\nf 9 10 11\nf 9 11 12\nf 5 6 10\nf 5 10 9\nf 6 7 11\nf 6 11 10\nf 7 8 12\nf 7 12 11\nf 8 5 9\nf 8 9 12"
    (tmp_path / "g.obj").write_text(f"mtllib g.mtl\n{v}\no {{C9D4A5CF-094A-47DA-97E4-4A3BFD75D3AE}}\n"
                                    f"usemtl {{C9D4A5CF-094A-47DA-97E4-4A3BFD75D3AE}}\n{f}\n")
    spec = spec_from_file(tmp_path / "g.obj", _cfg(tmp_path / "g.obj"))
    assert [round(o.z_max, 1) for o in spec.objects[1:]] == [6.0]


def test_directory_given_as_a_file(tmp_path, capsys):
    (tmp_path / "site.obj").mkdir()
    assert main(["-q", "scene", "--from-mesh", str(tmp_path / "site.obj"), "--out", str(tmp_path / "s")]) == 2
    assert "is a directory" in _err(capsys)


def test_no_origin_plans_without_mission_files(tmp_path, capsys):
    ground = trimesh.Trimesh([[-30, -30, 0], [30, -30, 0], [30, 30, 0], [-30, 30, 0]], [[0, 1, 2], [0, 2, 3]])
    house = trimesh.creation.box((10, 8, 6))
    house.apply_translation((0, 0, 3))
    path = tmp_path / "local.obj"
    trimesh.util.concatenate([ground, house]).export(path)
    assert main(["-q", "scene", "--from-mesh", str(path), "--out", str(tmp_path / "s")]) == 0
    assert json.loads((tmp_path / "s" / "scene.json").read_text())["origin"] is None
    capsys.readouterr()
    assert main(["-q", "plan", "--scene", str(tmp_path / "s"), "--gsd", "0.05", "--proxy", "box",
                 "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert "no mission files" in err and "--origin" in err
    assert (tmp_path / "r" / "plan.json").is_file() and not list((tmp_path / "r" / "mission").iterdir())


# -- honest proxies ---------------------------------------------------------------------------------
def test_builtin_proxies_report_their_deficit(mini_scene):
    meta = json.loads((mini_scene / "scene.json").read_text())
    d = {k: v["deficit"] for k, v in meta["proxies"].items()}
    assert d["inter"]["max_m"] <= 0.25                       # the tree's blob encloses its crown
    assert d["box"]["max_m"] > 5.0 and d["coarse"]["max_m"] > 5.0      # no trees by the paper's definition
    assert 0 < d["box"]["share_above_1m"] < 0.5


def test_derived_proxies_of_a_courtyard_block(tmp_path, capsys):
    path = write_cityjson(tmp_path / "court.city.json", courtyard_blocks(), origin=LV95)
    assert main(["-q", "scene", "--from-mesh", str(path), "--out", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    assert "proxy deficit against the GT" in out
    d = {k: v["deficit"] for k, v in json.loads((tmp_path / "s" / "scene.json").read_text())["proxies"].items()}
    assert d["inter"]["max_m"] <= 0.25 and d["box"]["max_m"] <= 0.25          # derived: within tolerance / bounding
    assert d["coarse"]["max_m"] > 10.0 and d["coarse"]["share_above_1m"] > 0.02   # main roof height: the 27 m wing sticks out


def test_collapsed_decimation_is_repaired(tmp_path, monkeypatch):
    import scenes.proxies as proxies

    real = proxies.decimate

    def collapsing(mesh, target):                 # a decimation that drops every other part's roof to the ground
        m = real(mesh, target)
        if target < len(mesh.faces) and mesh.vertices[:, 2].max() > 20:
            m = m.copy()
            m.vertices[:, 2] = np.minimum(m.vertices[:, 2], 3.0)
        return m

    monkeypatch.setattr(proxies, "decimate", collapsing)
    blocks = [{"id": "tower", "footprint": [(0, 0), (10, 0), (10, 10), (5, 14), (0, 10)], "height": 30.0},
              {"id": "low", "footprint": rect(20, 0, 30, 10), "height": 8.0}]
    path = write_cityjson(tmp_path / "t.city.json", blocks, origin=LV95)
    from scenes.build import gt_meshes

    spec = spec_from_file(path, _cfg(path))
    tri_heavy = spec.objects[0].parts
    spec.objects[0].parts = [(trimesh.Trimesh(m.vertices, m.faces).subdivide().subdivide(), mat) for m, mat in tri_heavy]
    mesh, d = proxies.checked_inter(spec, [m for m, _ in gt_meshes(spec)])
    assert d["max_m"] <= 0.25 and d["decimation_ratio"] > 0.25


def test_margin_is_raised_to_cover_the_deficit(mini_scene, tmp_path, capsys):
    args = ["-q", "plan", "--scene", str(mini_scene), "--gsd", "0.05", "--proxy", "box"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert "below the GT" in err and "margin raised from 2.0 to" in err
    plan = json.loads((tmp_path / "a" / "plan.json").read_text())
    deficit = json.loads((mini_scene / "scene.json").read_text())["proxies"]["box"]["deficit"]["max_m"]
    assert plan["config"]["sdsm"]["margin_m"] == pytest.approx(2.0 + deficit, abs=1e-6)
    assert plan["diagnostics"]["clearance"]["min_leg_m"] >= 2.0 + deficit - 1e-3
    assert main(args + ["--margin", "2.5", "--out", str(tmp_path / "b")]) == 0
    assert "more than half the 2.5 m margin you gave" in capsys.readouterr().err
    assert json.loads((tmp_path / "b" / "plan.json").read_text())["config"]["sdsm"]["margin_m"] == 2.5


# -- the site as it looks: a mesh's own textures ------------------------------------------------------
def _quadrants(px: int = 256) -> np.ndarray:
    img = np.zeros((px, px, 3), np.uint8)
    h = px // 2
    img[:h, :h] = (220, 30, 30)       # top-left red
    img[:h, h:] = (30, 200, 40)       # top-right green
    img[h:, :h] = (30, 40, 220)       # bottom-left blue
    img[h:, h:] = (230, 220, 40)      # bottom-right yellow
    return img


def _textured_wall(path: Path, fmt: str) -> Path:
    """A 40 x 40 m ground sheet (no texture) and a 10 x 10 m wall facing south (-y) at y = 0 whose texture
    has four coloured quadrants; written as OBJ + MTL + PNG (by hand, as photogrammetry tools write
    them) or as GLB (embedded texture)."""
    import cv2

    if fmt == "obj":
        cv2.imwrite(str(path.parent / "quadrants.png"), cv2.cvtColor(_quadrants(), cv2.COLOR_RGB2BGR))
        (path.parent / "wall.mtl").write_text("newmtl ground\nKd 0.5 0.5 0.5\nnewmtl facade\nKd 1 1 1\n"
                                              "map_Kd quadrants.png\n")
        path = path.with_suffix(".obj")
        path.write_text("mtllib wall.mtl\no ground\nv -20 -20 0\nv 20 -20 0\nv 20 20 0\nv -20 20 0\nusemtl ground\n"
                        "f 1 2 3\nf 1 3 4\no wall\nv -5 0 0\nv 5 0 0\nv 5 0 10\nv -5 0 10\n"
                        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl facade\nf 5/1 6/2 7/3\nf 5/1 7/3 8/4\n")
        return path
    from PIL import Image
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import SimpleMaterial

    wall = trimesh.Trimesh([[-5, 0, 0], [5, 0, 0], [5, 0, 10], [-5, 0, 10]], [[0, 1, 2], [0, 2, 3]], process=False)
    wall.visual = TextureVisuals(uv=[[0, 0], [1, 0], [1, 1], [0, 1]], material=SimpleMaterial(image=Image.fromarray(_quadrants())))
    ground = trimesh.Trimesh([[-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    out = path.with_suffix(".glb")
    trimesh.Scene({"wall": wall, "ground": ground}).export(out)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["obj", "glb"])
def test_textured_mesh_keeps_its_texture_in_the_render(tmp_path, fmt):
    from sgpg.geometry.camera import get_camera
    from sgpg.geometry.orientation import cam_from_world
    from sim.camera import render
    from sim.world import World

    path = _textured_wall(tmp_path / "wall", fmt)
    scene = tmp_path / "scene"
    assert main(["-q", "scene", "--from-mesh", str(path), "--origin", "47.0,8.0,400", "--out", str(scene)]) == 0
    world = World(scene, collision=False)
    try:
        cam = get_camera("p4rtk_sim")
        # 25 m south of the wall's centre, looking north (yaw 0) and level
        img = render(world, cam, cam_from_world(np.array([0.0, -25.0, 5.0]), 0.0, 0.0))
    finally:
        world.close()
    X = np.array([[-2.5, 0, 7.5], [2.5, 0, 7.5], [-2.5, 0, 2.5], [2.5, 0, 2.5]])    # the quadrant centres
    P = cam_from_world(np.array([0.0, -25.0, 5.0]), 0.0, 0.0)
    uvw = (X @ P[:, :3].T + P[:, 3]) @ cam.K.T
    uv = (uvw[:, :2] / uvw[:, 2:]).astype(int)
    expect = _quadrants()[[64, 64, 192, 192], [64, 192, 64, 192]].astype(float)
    got = img[uv[:, 1], uv[:, 0]].astype(float)
    # the renderer's lighting scales brightness across the wall: compare colours by direction
    unit = lambda c: c / np.linalg.norm(c, axis=-1, keepdims=True)   # noqa: E731
    match = np.linalg.norm(unit(got)[:, None, :] - unit(expect)[None, :, :], axis=2).argmin(axis=1)
    assert match.tolist() == [0, 1, 2, 3], (got, expect)
    assert (np.linalg.norm(unit(got) - unit(expect), axis=1) < 0.1).all()
    meta = json.loads((scene / "scene.json").read_text())
    assert len(meta["gt"]["parts"]) >= 2            # the wall's own texture is a part of its own


def test_scene_bounds_hold_the_ground_truth_below_the_ground(tmp_path):
    """A building whose feet stand 1 m below the given ground: scene.json's lower bound is the GT's, not 0."""
    from eval.cli import main

    box = trimesh.creation.box((10, 8, 11))
    box.apply_translation((0, 0, 4.5))                      # z from -1 to 10
    f = tmp_path / "low.obj"
    box.export(f)
    out = tmp_path / "scene"
    assert main(["-q", "scene", "--from-mesh", str(f), "--ground-z", "0", "--origin", "47.0,8.0,400", "--out",
                 str(out)]) == 0
    bounds = json.loads((out / "scene.json").read_text())["bounds"]
    assert bounds["min"][2] == pytest.approx(-1.0, abs=1e-6) and bounds["max"][2] >= 10.0 - 1e-6


def test_ground_surfaces_that_span_more_than_a_metre_are_said(tmp_path, caplog):
    """Den Haag's case: ground surfaces 2.7 m apart give their median, with a warning naming the spread."""
    import logging

    from scenes.cityjson import read_cityjson
    from scenes.ground import find_ground
    from tests.sites import rect, write_cityjson

    blocks = [{"id": "low", "footprint": rect(0, 0, 10, 10), "base": 400.0, "height": 8.0},
              {"id": "mid", "footprint": rect(20, 0, 30, 10), "base": 401.0, "height": 8.0},
              {"id": "high", "footprint": rect(40, 0, 50, 10), "base": 402.7, "height": 8.0}]
    f = write_cityjson(tmp_path / "slope.city.json", blocks, origin=(2600000.0, 1200000.0))
    with caplog.at_level(logging.WARNING, logger="scenes.ground"):
        g = find_ground(read_cityjson(f), None, f)
    assert g.spread_m == pytest.approx(2.7, abs=0.01) and 400.0 <= g.z <= 402.7
    assert any("span 2.7 m" in r.getMessage() for r in caplog.records)


def test_a_cityjsonseq_file_reads_as_its_cityjson(tmp_path):
    """The 3D BAG's tile format: a header line, then one feature a line with its own vertices."""
    from scenes.cityjson import read_cityjson
    from sgpg.errors import InputError
    from tests.sites import courtyard_blocks, write_cityjson

    whole = write_cityjson(tmp_path / "site.city.json", courtyard_blocks(), origin=(2600000.0, 1200000.0))
    doc = json.loads(whole.read_text())
    header = {k: v for k, v in doc.items() if k not in ("CityObjects", "vertices")} | {"CityObjects": {}, "vertices": []}
    lines = [json.dumps(header)]
    for oid, obj in doc["CityObjects"].items():
        used = sorted({i for g in obj["geometry"] for i in json.dumps(g["boundaries"]).replace("[", " ").replace(
            "]", " ").replace(",", " ").split() for i in [int(i)]})
        local = {old: new for new, old in enumerate(used)}

        def remap(b):
            return [remap(x) for x in b] if isinstance(b, list) else local[b]
        feature_obj = json.loads(json.dumps(obj))
        for g in feature_obj["geometry"]:
            g["boundaries"] = remap(g["boundaries"])
        lines.append(json.dumps({"type": "CityJSONFeature", "id": oid, "CityObjects": {oid: feature_obj},
                                 "vertices": [doc["vertices"][i] for i in used]}))
    seq = tmp_path / "site.city.jsonl"
    seq.write_text("\n".join(lines) + "\n")
    a, b = read_cityjson(whole), read_cityjson(seq)
    va = np.concatenate([p.vertices for p in a.parts])
    vb = np.concatenate([p.vertices for p in b.parts])
    assert len(a.parts) == len(b.parts) and np.allclose(np.sort(va, axis=0), np.sort(vb, axis=0))
    assert a.crs == b.crs
    bad = tmp_path / "bad.city.jsonl"
    bad.write_text(lines[0] + "\n" + json.dumps({"type": "Building"}) + "\n")
    with pytest.raises(InputError, match="line 2 is a 'Building', not a CityJSONFeature"):
        read_cityjson(bad)


def _parts_and_landuse(tmp_path):
    """A Building whose geometry lives in two BuildingParts (as in swissBUILDINGS3D and the 3D BAG), a long
    building whose centroid lies outside the box but which reaches into it, and a 300 m land-use polygon."""
    path = write_cityjson(tmp_path / "parts.city.json",
                          [{"id": "part-1", "footprint": rect(0, 0, 10, 10), "base": 431.0, "height": 12.0},
                           {"id": "part-2", "footprint": rect(10, 0, 20, 10), "base": 431.0, "height": 18.0},
                           {"id": "long", "footprint": rect(28, -2, 90, 6), "base": 431.0, "height": 9.0}],
                          origin=LV95)
    doc = json.loads(path.read_text())
    objs = doc["CityObjects"]
    for k in ("part-1", "part-2"):
        objs[k]["type"], objs[k]["parents"] = "BuildingPart", ["house"]
    objs["house"] = {"type": "Building", "children": ["part-1", "part-2"]}
    t = doc["transform"]
    n = len(doc["vertices"])
    ring = [(-150, -150), (150, -150), (150, 150), (-150, 150)]
    doc["vertices"] += [[round((LV95[0] + x - t["translate"][0]) / t["scale"][0]),
                         round((LV95[1] + y - t["translate"][1]) / t["scale"][1]),
                         round((431.0 - t["translate"][2]) / t["scale"][2])] for x, y in ring]
    objs["meadow"] = {"type": "LandUse", "geometry": [{"type": "MultiSurface", "lod": "1",
                                                        "boundaries": [[[n, n + 1, n + 2, n + 3]]]}]}
    path.write_text(json.dumps(doc))
    return path


def test_bbox_keeps_what_reaches_in_with_its_parts_and_clips_the_ground(tmp_path):
    """cjio's centroid rule kept the meadow (centred in the box) whole and left out the long building; a box
    around one BuildingPart found no object. Now: both parts of the house, the long building, the meadow cut."""
    from scenes.cityjson import CLIP_MARGIN_M, read_cityjson

    path = _parts_and_landuse(tmp_path)
    box = (LV95[0] + 2, LV95[1] + 2, LV95[0] + 30, LV95[1] + 8)          # one part, the long building's end
    src = read_cityjson(path, box)
    objs = {p.obj for p in src.parts}
    assert objs == {"house", "long", "meadow"}
    heights = sorted({round(float(p.vertices[:, 2].max()) - 431.0) for p in src.parts if p.obj == "house" and p.semantic == "roof"})
    assert heights == [12, 18]                                             # both parts of the house
    long_x = max(float(p.vertices[:, 0].max()) for p in src.parts if p.obj == "long")
    assert long_x == pytest.approx(LV95[0] + 90, abs=0.01)                 # a structure is kept whole
    meadow = np.concatenate([p.vertices for p in src.parts if p.obj == "meadow"])
    assert meadow[:, 0].min() == pytest.approx(box[0] - CLIP_MARGIN_M, abs=0.01)
    assert meadow[:, 1].max() == pytest.approx(box[3] + CLIP_MARGIN_M, abs=0.01)
    whole = read_cityjson(path)
    assert np.concatenate([p.vertices for p in whole.parts if p.obj == "meadow"])[:, 0].min() == pytest.approx(
        LV95[0] - 150, abs=0.01)


def test_a_group_reaching_into_the_box_does_not_bring_its_members_as_targets(tmp_path):
    """A CityObjectGroup (a district) lists every building: reaching into the box, it must not make the whole
    district a target, nor become the owner of its members' surfaces."""
    from scenes.cityjson import read_cityjson

    path = _three_blocks(tmp_path)
    doc = json.loads(path.read_text())
    objs = doc["CityObjects"]
    for k in ("a", "b", "c"):
        objs[k]["parents"] = ["district"]
    objs["district"] = {"type": "CityObjectGroup", "children": ["a", "b", "c"]}
    path.write_text(json.dumps(doc))
    box = (LV95[0] - 1, LV95[1] - 1, LV95[0] + 15, LV95[1] + 12)
    src = read_cityjson(path, box, reach=0.0)
    assert {p.obj for p in src.parts} == {"a"}
    near = read_cityjson(path, box, reach=50.0)
    assert {p.obj for p in near.parts if p.target} == {"a"} and {p.obj for p in near.parts if not p.target} == {"b", "c"}


def test_a_tree_the_box_proxy_misses_is_named_in_its_deficit_and_in_the_refusal(tmp_path, capsys):
    """A 35 m tree of 2 x 2 m is below the 2.5D proxies' smallest object: their deficit says it is vegetation,
    and a plan refused under the margin raised for it (no leg clears it below a 45 m ceiling) says why."""
    blocks = [{"id": "a", "footprint": rect(0, 0, 12, 10), "base": 431.0, "height": 9.0},
              {"id": "tree", "footprint": rect(20, 3, 22, 5), "base": 431.0, "height": 35.0}]
    path = write_cityjson(tmp_path / "t.city.json", blocks, origin=LV95)
    doc = json.loads(path.read_text())
    doc["CityObjects"]["tree"]["type"] = "SolitaryVegetationObject"
    path.write_text(json.dumps(doc))
    assert main(["-q", "scene", "--from-mesh", str(path), "--out", str(tmp_path / "s")]) == 0
    scene = json.loads((tmp_path / "s" / "scene.json").read_text())
    box = scene["proxies"]["box"]["deficit"]
    assert box["worst_kind"] == "vegetation" and box["by_kind"]["vegetation"]["max_m"] == pytest.approx(35.0, abs=0.1)
    assert box["by_kind"]["building"]["max_m"] < 0.1
    capsys.readouterr()
    code = main(["-q", "plan", "--scene", str(tmp_path / "s"), "--proxy", "box", "--gsd", "0.05", "--max-altitude",
                 "45", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert "(its vegetation 35.00 m)" in err                      # the warning that raises the margin names it
    assert code == 2 and "the safety margin was raised to 37.0 m" in err.splitlines()[-1]
    assert "its vegetation" in err.splitlines()[-1]


def test_geometry_instances_are_placed_at_their_reference_points(tmp_path):
    """Three trees of one template (a 2 x 2 x 10 m block, scaled 1.5 x up on the third): each where its
    reference point says, and the ones outside a --bbox near it kept as obstacles."""
    from scenes.cityjson import read_cityjson

    path = _three_blocks(tmp_path)
    doc = json.loads(path.read_text())
    t = doc["transform"]
    n = len(doc["vertices"])
    spots = [(40.0, 0.0), (60.0, 0.0), (80.0, 0.0)]
    doc["vertices"] += [[round((LV95[0] + x - t["translate"][0]) / t["scale"][0]),
                         round((LV95[1] + y - t["translate"][1]) / t["scale"][1]),
                         round((431.0 - t["translate"][2]) / t["scale"][2])] for x, y in spots]
    cube = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 10], [1, -1, 10], [1, 1, 10], [-1, 1, 10]]
    faces = [[[4, 5, 6, 7]], [[0, 1, 5, 4]], [[1, 2, 6, 5]], [[2, 3, 7, 6]], [[3, 0, 4, 7]]]
    doc["geometry-templates"] = {"templates": [{"type": "MultiSurface", "lod": "2", "boundaries": faces}],
                                 "vertices-templates": cube}
    for k, s in enumerate((1.0, 1.0, 1.5)):
        m = [s, 0, 0, 0, 0, s, 0, 0, 0, 0, s, 0, 0, 0, 0, 1]
        doc["CityObjects"][f"tree-{k}"] = {"type": "SolitaryVegetationObject", "geometry": [
            {"type": "GeometryInstance", "template": 0, "boundaries": [n + k], "transformationMatrix": m}]}
    path.write_text(json.dumps(doc))
    src = read_cityjson(path)
    trees = {p.obj: p for p in src.parts if p.obj.startswith("tree")}
    for k, (x, y) in enumerate(spots):
        v = trees[f"tree-{k}"].vertices
        assert v[:, :2].mean(axis=0) == pytest.approx([LV95[0] + x, LV95[1] + y], abs=0.01)
        assert v[:, 2].max() - 431.0 == pytest.approx(10.0 * (1.5 if k == 2 else 1.0), abs=0.01)
        assert trees[f"tree-{k}"].kind == "vegetation"
    box = (LV95[0] + 58, LV95[1] - 2, LV95[0] + 62, LV95[1] + 2)
    cut = read_cityjson(path, box, reach=25.0)
    assert {p.obj for p in cut.parts if p.target} == {"tree-1"}
    assert {p.obj for p in cut.parts if not p.target} == {"tree-0", "tree-2"}
