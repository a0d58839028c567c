import json

import trimesh

from eval.cli import main
from tests.test_proxy import _box_on_ground


def test_scene_list(capsys):
    assert main(["scene", "--list"]) == 0
    out = capsys.readouterr().out
    assert "town" in out and "campus" in out


def test_unknown_scene_is_one_line_and_leaves_nothing(tmp_path, capsys):
    rc = main(["-q", "scene", "atlantis", "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "unknown scene" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_failure_mid_generation_leaves_no_folder(tmp_path, monkeypatch, capsys):
    import scenes.build as build
    from sgpg.errors import SgpgError

    def boom(spec, gt=None):
        raise SgpgError("proxy generation failed")

    monkeypatch.setattr(build, "build_proxies", boom)
    rc = main(["-q", "scene", "mini", "--out", str(tmp_path / "s")])
    assert rc == 2
    assert list(tmp_path.iterdir()) == []   # neither the folder nor its temporary sibling remains


def test_refuses_non_empty_out(tmp_path, capsys):
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "keep.txt").write_text("mine")
    assert main(["-q", "scene", "mini", "--out", str(tmp_path / "s")]) == 2
    assert (tmp_path / "s" / "keep.txt").read_text() == "mine"
    assert "--overwrite" in capsys.readouterr().err


def test_from_mesh_import(tmp_path):
    src = tmp_path / "site.ply"
    m = _box_on_ground()
    m.apply_translation((500_000.0, 4_000_000.0, 120.0))   # projected coordinates, ground at 120 m
    m.export(src)
    out = tmp_path / "scene"
    assert main(["-q", "scene", "--from-mesh", str(src), "--out", str(out), "--no-size-check"]) == 0
    meta = json.loads((out / "scene.json").read_text())
    assert meta["import_offset_m"] == [-500_000.0, -4_000_000.0, -120.0]
    objs = [o for o in meta["objects"] if o["in_2p5d"]]
    assert len(objs) == 1
    # the outline covers every cell the house touches (conservative): a little more than its 80 m^2
    assert abs(objs[0]["roof_z"] - 6.0) < 0.01 and 80.0 <= objs[0]["footprint_area_m2"] <= 100.0
    box = trimesh.load(out / "proxy_box.obj", force="mesh")
    assert abs(box.vertices[:, 2].max() - 6.0) < 0.01
    assert (out / "gt_parts" / "part_00.png").is_file()


def test_plan_cli_errors_are_one_line(mini_scene, tmp_path, capsys):
    rc = main(["-q", "plan", "--scene", str(mini_scene), "--camera", "nope", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "unknown camera preset" in err[0]
    rc = main(["-q", "plan", "--scene", str(tmp_path / "missing"), "--out", str(tmp_path / "r")])
    assert rc == 2 and "does not exist" in capsys.readouterr().err


def test_plan_cli_byte_identical(mini_scene, tmp_path):
    args = ["-q", "plan", "--scene", str(mini_scene), "--proxy", "box", "--gsd", "0.04", "--no-compare"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "plan.json").read_bytes() == (tmp_path / "b" / "plan.json").read_bytes()


def test_overlap_cli(capsys):
    assert main(["overlap", "--camera", "p4rtk"]) == 0
    out = capsys.readouterr().out
    assert "forward 0.50, side 0.50" in out
    assert main(["overlap", "--width", "100"]) == 2
