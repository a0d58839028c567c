"""The bad-input and fault matrix: every case ends in one line on stderr with the documented exit code,
no traceback, and no partial or stale file trusted."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

from eval.cli import main
from sgpg.contract.files import dumps

ROOT = Path(__file__).resolve().parents[1]


def _err_line(capsys) -> str:
    cap = capsys.readouterr()
    lines = [l for l in cap.err.strip().splitlines() if not l.startswith("sgpg: WARNING")]   # warnings may precede it
    assert "Traceback" not in cap.err and "Traceback" not in cap.out
    assert len(lines) == 1, cap.err
    return lines[0]


@pytest.fixture()
def planned(mini_scene, mini_plan, tmp_path):
    """A run folder with the mini scene linked and a plan, as `sgpg plan` leaves it."""
    run = tmp_path / "run"
    run.mkdir()
    os.symlink(mini_scene, run / "scene")
    result, _ = mini_plan
    (run / "plan.json").write_text(dumps(result.plan))
    return run


def _blank_flight(run: Path, n: int = 8) -> None:
    """A flight whose images have no texture at all (SfM fails at once: a complete, failed result)."""
    images = run / "flight" / "images"
    images.mkdir(parents=True, exist_ok=True)
    caps = []
    for k in range(n):
        cv2.imwrite(str(images / f"{k:04d}.png"), np.full((48, 64, 3), 128, np.uint8))
        p = [k * 2.0, 0.0, 20.0]
        caps.append({"image": f"images/{k:04d}.png", "viewpoint_id": 0, "position_commanded": p, "position_actual": p,
                     "position_reported": p, "cam_from_world": np.eye(3, 4).tolist(), "yaw_deg": 0.0,
                     "pitch_deg": -90.0, "t_s": float(k), "energy_j": 0.0})
    (run / "flight" / "captures.json").write_text(json.dumps(caps))


# -- user errors: exit 2, one line ----------------------------------------------------------------
def test_plan_without_out(mini_scene, capsys):
    assert main(["-q", "plan", "--scene", str(mini_scene)]) == 2
    assert "--out" in _err_line(capsys)


def test_scene_given_as_its_json_file(mini_scene, tmp_path, capsys):
    assert main(["-q", "plan", "--scene", str(mini_scene / "scene.json"), "--out", str(tmp_path / "r")]) == 2
    assert "give its folder" in _err_line(capsys)


@pytest.mark.parametrize("text, expect", [("1.5", "ambiguous"), ("0", "fraction"), ("120", "percentage"),
                                          ("53-", "FORWARD"), ("abc", "not a number"), ("0.999", "above 0.9")])
def test_overlap_values_refused(mini_scene, tmp_path, capsys, text, expect):
    assert main(["-q", "plan", "--scene", str(mini_scene), "--overlap", text, "--out", str(tmp_path / "r")]) == 2
    assert expect in _err_line(capsys)
    assert not (tmp_path / "r" / "plan.json").exists()


def test_overlap_percent_forms_agree():
    from sgpg.parsing import parse_overlap

    assert parse_overlap("53") == parse_overlap("53%") == parse_overlap("0.53") == (0.53, 0.53)
    assert parse_overlap("66-33") == parse_overlap("66,33") == parse_overlap("0.66,0.33") == (0.66, 0.33)
    assert parse_overlap("2") == (0.02, 0.02) and parse_overlap("99") == (0.99, 0.99)


def test_fly_on_truncated_plan(planned, capsys):
    text = (planned / "plan.json").read_text()
    (planned / "plan.json").write_text(text[: len(text) // 2])
    assert main(["-q", "fly", "--run", str(planned)]) == 2
    assert "not valid JSON" in _err_line(capsys)
    assert not (planned / "flight").exists()


@pytest.mark.parametrize("bad, expect", [(float("nan"), "not finite"), (None, "missing 'position'"),
                                         ("12", "expected a number")])
def test_fly_on_plan_with_bad_position(planned, capsys, bad, expect):
    doc = json.loads((planned / "plan.json").read_text())
    doc["viewpoints"][3]["position"] = None if bad is None else [1.0, bad, 2.0]
    (planned / "plan.json").write_text(json.dumps(doc))        # json writes NaN as a bare NaN token
    assert main(["-q", "fly", "--run", str(planned)]) == 2
    line = _err_line(capsys)
    assert expect in line and "viewpoints[3]" in line
    assert not (planned / "flight").exists() and not list(planned.glob(".staging-*"))


def test_plan_route_to_missing_viewpoint(planned, capsys):
    doc = json.loads((planned / "plan.json").read_text())
    doc["route"][0] = 99_999
    (planned / "plan.json").write_text(json.dumps(doc))
    assert main(["-q", "fly", "--run", str(planned)]) == 2
    assert "does not exist" in _err_line(capsys)


@pytest.mark.parametrize("content, expect", [('{"name": "mini", "metrics": {"fscore.0.1": {"val', "not valid JSON"),
                                             ("[1, 2, 3]", "expected a JSON object"),
                                             ('{"name": "m", "metrics": {"fscore.0.1": {"value": "high", '
                                              '"direction": "quality"}}}', "expected a number"),
                                             ('{"name": "m", "metrics": {"fscore.0.1": {"value": 0.9, '
                                              '"direction": "upwards"}}}', "not one of")])
def test_regress_with_bad_baseline(tmp_path, capsys, content, expect):
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text(json.dumps({"status": "ok", "fscore": {"0.1": 0.9}}))
    (tmp_path / "b.json").write_text(content)
    assert main(["regress", "--baseline", str(tmp_path / "b.json"), "--run", str(run)]) == 2
    assert expect in _err_line(capsys)


@pytest.mark.parametrize("content, expect", [('{"status": "ok", "fsc', "not valid JSON"), ("[]", "expected a JSON object"),
                                             ('{"status": "ok", "fscore": {"0.1": "high"}}', "expected a number"),
                                             ('{"status": "ok", "fscore": {"0.1": 1.7}}', "outside"),
                                             ('{"fscore": {"0.1": 0.9}}', "missing 'status'")])
def test_regress_with_bad_metrics(tmp_path, capsys, content, expect):
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text(content)
    base = ROOT / "baselines" / "mini.json"
    assert main(["regress", "--baseline", str(base), "--run", str(run)]) == 2
    assert expect in _err_line(capsys)


def test_regress_on_a_directory_given_as_baseline(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.json").write_text('{"status": "ok"}')
    assert main(["regress", "--baseline", str(tmp_path), "--run", str(tmp_path / "run")]) == 2
    assert "is a directory" in _err_line(capsys)


def test_capture_image_outside_its_folder(planned, capsys, tmp_path):
    _blank_flight(planned)
    caps = json.loads((planned / "flight" / "captures.json").read_text())
    outside = tmp_path / "outside"
    outside.mkdir()
    cv2.imwrite(str(outside / "x.png"), np.zeros((8, 8, 3), np.uint8))
    caps[2]["image"] = "../../outside/x.png"
    (planned / "flight" / "captures.json").write_text(json.dumps(caps))
    assert main(["-q", "reconstruct", "--run", str(planned)]) == 2
    assert "leaves its folder" in _err_line(capsys)
    assert not (planned / "recon").exists()


def test_scene_mesh_path_outside_its_folder(mini_scene, tmp_path, capsys):
    scene = tmp_path / "scene"
    shutil.copytree(mini_scene, scene)
    meta = json.loads((scene / "scene.json").read_text())
    meta["proxies"]["inter"]["mesh"] = "../../etc/passwd"
    (scene / "scene.json").write_text(json.dumps(meta))
    assert main(["-q", "plan", "--scene", str(scene), "--out", str(tmp_path / "r")]) == 2
    assert "leaves its folder" in _err_line(capsys)


def test_box_in_millimetres_without_units_is_refused_quickly(tmp_path, capsys):
    box = trimesh.creation.box((10_000, 8_000, 6_000))      # a 10 m box written in millimetres
    box.apply_translation((0, 0, 3_000))
    box.export(tmp_path / "box.ply")
    assert main(["-q", "scene", "--from-mesh", str(tmp_path / "box.ply"), "--out", str(tmp_path / "s")]) == 2
    line = _err_line(capsys)
    assert "--units" in line and "cells" in line
    assert not (tmp_path / "s").exists()


# -- state faults: nothing stale is trusted --------------------------------------------------------
def test_replan_with_another_scene_replaces_the_link(mini_scene, tmp_path, capsys):
    other = tmp_path / "other"
    shutil.copytree(mini_scene, other)
    run = tmp_path / "run"
    base = ["-q", "plan", "--gsd", "0.05", "--proxy", "box", "--out", str(run), "--set", "plan.planner.route.iterations=3"]
    assert main(base + ["--scene", str(mini_scene)]) == 0
    assert (run / "scene").resolve() == mini_scene.resolve()
    assert main(base + ["--scene", str(other)]) == 2              # protected without --overwrite
    assert "--overwrite" in _err_line(capsys)
    assert main(base + ["--scene", str(other), "--overwrite"]) == 0
    assert (run / "scene").resolve() == other.resolve()


def _reconstruct_in_subprocess(run: Path, die_in: str) -> int:
    """`sgpg reconstruct --overwrite` in a child process that dies (os._exit, no cleanup) inside `die_in`."""
    code = f"""
import os, sys
import eval.reconstruction.sfm, eval.pipeline.runner
if {die_in!r} == "sfm":
    def dying(*a, **k):
        (a[3] / "sparse").mkdir(parents=True, exist_ok=True)
        (a[3] / "database.db").write_bytes(b"half-written")
        os._exit(9)
    eval.reconstruction.sfm.run_sfm = dying
else:
    real = os.replace
    def dying_replace(a, b):
        real(a, b)
        if ".staging-" in str(a) and ".staging-" not in str(b):     # the first output moved into place
            os._exit(9)
    eval.pipeline.runner.os.replace = dying_replace
from eval.cli import main
sys.exit(main(["-q", "reconstruct", "--run", {str(run)!r}, "--overwrite"]))
"""
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True).returncode


@pytest.mark.slow
def test_killed_reconstruct_is_never_trusted(planned):
    from eval.config import RunConfig
    from eval.pipeline.runner import Runner, get_stage

    _blank_flight(planned)
    assert main(["-q", "reconstruct", "--run", str(planned)]) == 1          # aerial triangulation failed: a result
    summary = (planned / "recon" / "summary.json").read_bytes()
    stage = get_stage("reconstruct")
    assert Runner(planned, RunConfig()).up_to_date(stage)
    # killed while reconstructing: the previous outputs are untouched and still consistent
    assert _reconstruct_in_subprocess(planned, "sfm") == 9
    assert (planned / "recon" / "summary.json").read_bytes() == summary
    assert not (planned / "recon" / "database.db").read_bytes().startswith(b"half")
    assert Runner(planned, RunConfig()).up_to_date(stage)
    # killed while moving the outputs into place: the record was dropped first, so it is redone
    assert _reconstruct_in_subprocess(planned, "move") == 9
    assert not Runner(planned, RunConfig()).up_to_date(stage)
    assert main(["-q", "reconstruct", "--run", str(planned)]) == 2          # not replaced without --overwrite
    assert main(["-q", "reconstruct", "--run", str(planned), "--overwrite"]) == 1
    assert not list(planned.glob(".staging-*"))
    # outputs changed behind the ledger's back (the old fault: recon/sparse emptied) are not trusted either
    assert Runner(planned, RunConfig()).up_to_date(stage)
    for f in (planned / "recon" / "sparse").iterdir():
        f.unlink()
    (planned / "recon" / "sparse" / "stray").write_text("x")
    assert not Runner(planned, RunConfig()).up_to_date(stage)


# -- internal errors: exit 3, one line naming the log ----------------------------------------------
def test_internal_error_names_its_log(planned, capsys, monkeypatch):
    import sgpg.plan.planner

    def bug(*a, **k):
        raise ZeroDivisionError("a bug deep inside")

    monkeypatch.setattr(sgpg.plan.planner, "build_site", bug)
    assert main(["-q", "plan", "--scene", str(planned / "scene"), "--out", str(planned), "--overwrite"]) == 3
    line = _err_line(capsys)
    assert "internal error" in line and "a bug deep inside" in line
    log = Path(line.split("traceback in ")[1].rstrip(")"))
    assert log.is_file() and "ZeroDivisionError" in log.read_text() and "Traceback" in log.read_text()


# -- nearly useless plans and inverted proxies warn -----------------------------------------------
def test_inverted_proxy_is_fixed_with_a_warning(mini_scene, tmp_path, capsys):
    scene = tmp_path / "scene"
    shutil.copytree(mini_scene, scene)
    m = trimesh.load(scene / "proxy_box.obj", force="mesh")
    m.invert()
    m.export(scene / "proxy_box.obj")
    assert main(["-q", "plan", "--scene", str(scene), "--proxy", "box", "--gsd", "0.05", "--out", str(tmp_path / "r"),
                ]) == 0
    err = capsys.readouterr().err
    assert "normals" in err and "inward" in err
    good = tmp_path / "good"
    assert main(["-q", "plan", "--scene", str(mini_scene), "--proxy", "box", "--gsd", "0.05", "--out", str(good),
                ]) == 0
    a = json.loads((tmp_path / "r" / "plan.json").read_text())["metrics"]
    b = json.loads((good / "plan.json").read_text())["metrics"]
    assert a["n_viewpoints"] == b["n_viewpoints"] and a["reconstructable_fraction"] >= 0.9


def test_nearly_useless_plan_warns(planned, capsys, monkeypatch):
    import sgpg.plan.planner

    monkeypatch.setattr(sgpg.plan.planner, "reconstructable_fraction", lambda H, cfg: 0.03)
    assert main(["-q", "plan", "--scene", str(planned / "scene"), "--gsd", "0.05", "--proxy", "box",
                 "--out", str(planned), "--overwrite"]) == 0
    assert "nearly useless" in capsys.readouterr().err
