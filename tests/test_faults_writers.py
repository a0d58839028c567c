"""Trust under faults: one writer per run folder, read-only commands that only read, environment errors
that are one line and exit 2, checked writes, and a failed run that vouches for nothing old."""

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from eval.cli import main
from sgpg.contract.files import dumps

ROOT = Path(__file__).resolve().parents[1]
PLAN = ["plan", "--gsd", "0.05", "--proxy", "box", "--planner", "sgpg-v1", "--set", "plan.planner.route.iterations=3"]


def _one_line(capsys) -> str:
    cap = capsys.readouterr()
    lines = [line for line in cap.err.strip().splitlines() if not line.startswith("sgpg: WARNING")]
    assert "Traceback" not in cap.err and len(lines) == 1, cap.err
    return lines[0]


HOLDER = """
import sys, time
from eval.pipeline import lock
lock.acquire(sys.argv[1], command="sgpg run --out held")
print("held", flush=True)
time.sleep(120)
"""


def _hold(run: Path) -> subprocess.Popen:
    """Another process that holds the folder's lock (as a running sgpg does) until it is killed."""
    run.mkdir(parents=True, exist_ok=True)
    p = subprocess.Popen([sys.executable, "-c", HOLDER, str(run / ".sgpg.lock")], cwd=ROOT, stdout=subprocess.PIPE,
                         text=True)
    assert p.stdout.readline().strip() == "held"
    return p


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if not p.is_symlink() and p.is_file()}


def test_a_second_writer_is_refused_in_one_line_and_a_dead_holders_lock_is_taken_over(tmp_path, mini_scene, capsys):
    run = tmp_path / "run"
    holder = _hold(run)
    try:
        assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 2
        line = _one_line(capsys)
        assert "in use by another sgpg" in line and f"PID {holder.pid}" in line and "sgpg run --out held" in line
        assert not (run / "plan.json").exists() and not (run / "stages.json").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 0     # the dead holder's lock
    assert (run / "plan.json").is_file()
    assert f"took over the lock of PID {holder.pid}" in (run / "sgpg.log").read_text()


def test_two_plans_started_together_leave_one_result(tmp_path, mini_scene):
    run = tmp_path / "run"
    cmd = [sys.executable, "-m", "eval.cli", "-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]
    procs = [subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    rcs = sorted(rc for rc, _ in outs)
    assert rcs in ([0, 0], [0, 2]), outs
    for rc, err in outs:
        if rc == 2:
            assert "in use by another sgpg" in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    json.loads((run / "plan.json").read_text())
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "plan: up to date" in again.stdout             # the ledger matches the files


def test_read_only_commands_and_up_to_date_stages_write_nothing(tmp_path, mini_scene, capsys):
    run = tmp_path / "run"
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 0
    (run / "metrics.json").write_text(json.dumps({"format": 1, "status": "ok", "fscore": {"0.1": 0.9},
                                                  "precision": {"0.1": 0.9}, "recall": {"0.1": 0.9}}))
    base = tmp_path / "base.json"
    base.write_text(json.dumps({"name": "run", "run": {"scene": "mini", "planner": "sgpg-v1", "proxy": "box",
                                                      "camera": "p4rtk_sim", "gsd_m": 0.05},
                                "metrics": {"fscore.0.1": {"value": 0.8, "direction": "quality", "abs": 0.01}}}))
    before = _snapshot(run)
    time.sleep(0.02)
    assert main(["-q", "regress", "--run", str(run), "--baseline", str(base)]) == 1     # not a finished run
    assert main(["-q", "check", "--run", str(run)]) == 0
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 0    # up to date: nothing to do
    capsys.readouterr()
    assert _snapshot(run) == before


def test_environment_problems_are_one_line_and_exit_2(tmp_path, mini_scene, capsys, monkeypatch):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(a_file)]) == 2
    assert "is a file" in _one_line(capsys)
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(a_file / "run")]) == 2
    assert "Not a directory" in _one_line(capsys)
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", ""]) == 2
    assert "empty path" in _one_line(capsys)

    run = tmp_path / "run"
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 0
    good = (run / "plan.json").read_bytes()
    import sgpg.contract.records as records

    def full_disk(path, text):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(records, "write_text_atomic", full_disk)
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run), "--overwrite", "--route-seed", "4"]) == 2
    assert "No space left on device" in _one_line(capsys)
    assert (run / "plan.json").read_bytes() == good                                   # nothing lost or half-written


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("sgpg ")


def test_a_damaged_photograph_is_refused_by_name(tmp_path, mini_plan):
    from eval.stages.reconstruct import load_flight
    from sgpg.contract.paths import RunPaths
    from sgpg.errors import InputError

    paths = RunPaths(tmp_path / "run")
    paths.images.mkdir(parents=True)
    mini_plan[0].record.write(paths.plan_json)
    caps = []
    for k in range(3):
        cv2.imwrite(str(paths.images / f"{k:04d}.png"), np.full((48, 64, 3), 100 + k, np.uint8))
        p = [k * 2.0, 0.0, 20.0]
        caps.append({"image": f"images/{k:04d}.png", "viewpoint_id": 0, "position_commanded": p, "position_actual": p,
                     "position_reported": p, "cam_from_world": np.eye(3, 4).tolist(), "yaw_deg": 0.0,
                     "pitch_deg": -90.0, "t_s": float(k), "energy_j": 0.0})
    paths.captures_json.write_text(json.dumps(caps))
    assert len(load_flight(paths)[1]) == 3
    damaged = paths.images / "0001.png"
    damaged.write_bytes(damaged.read_bytes()[:40])                                    # truncated
    with pytest.raises(InputError, match="0001.png is damaged"):
        load_flight(paths)


def test_a_photograph_the_disk_does_not_take_is_an_error_not_a_gap(tmp_path, monkeypatch):
    import sim.recorder as recorder

    bgr = np.full((8, 8, 3), 7, np.uint8)
    recorder.write_image(tmp_path / "ok.png", bgr)
    assert (cv2.imread(str(tmp_path / "ok.png")) == bgr).all()
    real_open = open

    class Lossy:                                           # a disk that takes all but the file's last bytes
        def __init__(self, f):
            self.f = f

        def write(self, data):
            return self.f.write(data[:-5])

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

    monkeypatch.setattr(recorder, "open", lambda path, mode="r": Lossy(real_open(path, mode)) if "w" in mode
                        else real_open(path, mode), raising=False)
    with pytest.raises(OSError, match="does not read back"):
        recorder.write_image(tmp_path / "lost.png", bgr)


def test_a_failed_run_vouches_for_no_earlier_score(tmp_path):
    from eval.pipeline.harness import record_failure
    from sgpg.contract.paths import RunPaths
    from sgpg.contract.records import MetricsRecord

    paths = RunPaths(tmp_path)
    paths.metrics_json.write_text(dumps({"format": 1, "status": "ok", "fscore": {"0.1": 0.97}, "precision": {"0.1": 0.97},
                                         "recall": {"0.1": 0.97}, "n_images": 60, "n_registered": 60}))
    for p in (paths.report_md, paths.report_png):
        p.write_text("old")
    record_failure(paths, "fly", RuntimeError("the battery is too small"))
    m = MetricsRecord.from_json(paths.metrics_json)
    assert m.status == "failed at fly: the battery is too small" and not m.ok and m.fscore == {} and m.n_images == 0
    assert m.extra["previous"]["fscore"] == {"0.1": 0.97} and m.extra["previous"]["status"] == "ok"
    assert not paths.report_md.exists() and not paths.report_png.exists()


def test_what_differs_is_named_and_explain_runs_nothing(tmp_path, mini_scene, capsys):
    run = tmp_path / "run"
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 0
    capsys.readouterr()
    changed = [a if a != "0.05" else "0.04" for a in PLAN]
    assert main(["-q", *changed, "--scene", str(mini_scene), "--out", str(run)]) == 2
    assert "setting planner.geometry.gsd_m 0.05 -> 0.04" in _one_line(capsys)
    (run / "plan.png").write_bytes(b"edited")
    before = _snapshot(run)
    run_cmd = ["run", *changed[1:], "--scene", str(mini_scene), "--until", "fly", "--out", str(run), "--explain"]
    assert main(["-q", *run_cmd]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "scene: up to date"
    assert out[1].startswith("plan: would run: setting planner.geometry.gsd_m 0.05 -> 0.04") and "plan.png" in out[1]
    assert out[2].startswith("fly: would run:")
    assert _snapshot(run) == before


def test_a_scene_is_not_replaced_under_its_results_without_overwrite(tmp_path, mini_scene, capsys):
    run = tmp_path / "run"
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 0
    plan = (run / "plan.json").read_bytes()
    capsys.readouterr()
    assert main(["-q", "run", "--scene", "zhlp", "--until", "scene", "--out", str(run)]) == 2
    line = _one_line(capsys)
    assert "would replace" in line and "--overwrite" in line and "plan" in line
    assert (run / "plan.json").read_bytes() == plan and (run / "scene").resolve() == mini_scene.resolve()


def test_progress_is_plain_lines_when_not_on_a_terminal(capsys):
    from eval.cli.progress import StageBar

    bar = StageBar("fly")
    for k in range(101):
        bar(k, 100, "photographs" if k < 50 else "landing")
    bar.close()
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert "\r" not in err and 10 <= len(lines) <= 13 and lines[-1].startswith("sgpg: fly: landing 100/100")


def test_a_flight_flown_again_to_the_same_images_keeps_the_model():
    from eval.config import RunConfig
    from eval.pipeline.runner import get_stage
    from sgpg.contract.paths import RunPaths

    paths = RunPaths("/run")
    ins = get_stage("reconstruct").inputs(paths, RunConfig())
    assert paths.flight_summary not in ins and paths.telemetry_csv not in ins and paths.flight not in ins
    assert {paths.plan_json, paths.captures_json, paths.images} == set(ins)


@pytest.mark.parametrize("name, content, says", [
    ("empty.obj", b"", "is empty"), ("zeros.obj", b"\0" * 200_000, "NUL bytes"),
    ("words.obj", b"hello world\n" * 1000, "no vertex line"), ("noise.ply", bytes(range(256)) * 400, "start with 'ply'"),
    ("big.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 50000000\nproperty float x\nproperty float y\n"
                b"property float z\nend_header\n" + b"\1" * 5000, "declares at least 600,000,000 bytes"),
    ("short.stl", b"\7" * 1000, "triangles"), ("bad.glb", b"GLTF" + b"\0" * 100, "glTF magic"),
    ("site.json", b"not json", "JSON object")])
def test_a_garbage_file_is_refused_before_it_is_parsed(tmp_path, capsys, name, content, says):
    f = tmp_path / name
    f.write_bytes(content)
    assert main(["-q", "plan", "--scene", str(f), "--out", str(tmp_path / "run")]) == 2
    assert says in _one_line(capsys)


def test_sniffing_reads_a_bounded_head_of_a_large_file(tmp_path, monkeypatch):
    """A 200 MB file of zeros is refused after reading 64 KB of it."""
    from sgpg.errors import InputError
    from sgpg.site import sniff

    f = tmp_path / "huge.obj"
    with open(f, "wb") as out:
        out.truncate(200 * 2**20)                       # sparse: 200 MB of zeros, no disk used
    read = []
    real_open = open

    def counting_open(path, mode="r", *a, **kw):
        h = real_open(path, mode, *a, **kw)
        real_read = h.read
        h.read = lambda n=-1: read.append(n) or real_read(n)
        return h

    monkeypatch.setattr(sniff, "open", counting_open, raising=False)
    with pytest.raises(InputError, match="NUL bytes"):
        sniff.sniff(f)
    assert read == [sniff.HEAD]


def _mount(*args) -> None:
    subprocess.run(["mount", *args], check=True, capture_output=True)


@pytest.mark.slow
def test_a_disk_that_fills_during_the_flight_leaves_no_flight_and_one_line(tmp_path, mini_scene, capsys):
    """A real full disk (a 6 MB tmpfs under the run folder): fly stops with one line, exit 2, nothing is
    recorded complete; freed, the same command flies the whole plan."""
    disk = tmp_path / "disk"
    disk.mkdir()
    _mount("-t", "tmpfs", "-o", "size=6m", "tmpfs", str(disk))
    try:
        run = disk / "run"
        assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(run)]) == 0
        capsys.readouterr()
        assert main(["-q", "fly", "--run", str(run)]) == 2
        line = _one_line(capsys)
        assert "No space left on device" in line and ".staging-fly/flight/images/" in line, line
        assert not (run / "flight").exists() and "fly" not in json.loads((run / "stages.json").read_text())["stages"]
        _mount("-o", "remount,size=200m", str(disk))
        assert main(["-q", "fly", "--run", str(run)]) == 0
        caps = json.loads((run / "flight" / "captures.json").read_text())
        plan = json.loads((run / "plan.json").read_text())
        assert len(caps) == len(plan["viewpoints"]) and all((run / "flight" / c["image"]).is_file() for c in caps)
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


@pytest.mark.slow
def test_a_read_only_run_folder_can_be_checked_but_not_written(tmp_path, mini_scene, capsys):
    src, ro = tmp_path / "src", tmp_path / "ro"
    assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(src / "run")]) == 0
    ro.mkdir()
    _mount("--bind", str(src), str(ro))
    try:
        _mount("-o", "remount,bind,ro", str(ro))
        capsys.readouterr()
        assert main(["-q", "check", "--run", str(ro / "run")]) == 0
        assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(ro / "run")]) == 0     # up to date
        capsys.readouterr()
        assert main(["-q", *PLAN, "--scene", str(mini_scene), "--out", str(ro / "run"), "--overwrite"]) == 2
        assert "Read-only file system" in _one_line(capsys)
    finally:
        subprocess.run(["umount", "-l", str(ro)], capture_output=True)


@pytest.mark.parametrize("crs, xy, z, says", [
    ("EPSG:4978", (3.9e6, 3.0e5), 5.0e6, "geocentric"),
    ("EPSG:28992", (0.0, 0.0), 0.0, "outside the area of use of EPSG:28992"),
    ("EPSG:2056", (0.0, 0.0), 400.0, "outside the area of use of EPSG:2056"),
    ("EPSG:32632", (500000.0, 5300000.0), 20000.0, "outside -500 to 9,000 m")])
def test_frames_that_cannot_be_the_sites_are_refused(crs, xy, z, says):
    from scenes.georef import make_georef
    from sgpg.errors import InputError

    with pytest.raises(InputError, match=says):
        make_georef(crs, None, np.array(xy), z)
    assert make_georef("EPSG:28992", None, np.array([90900.0, 435650.0]), 0.0).origin[0] == pytest.approx(51.9, abs=0.1)
    with pytest.raises(InputError, match="--origin puts the site's ground at 12,000 m"):
        make_georef(None, (47.0, 8.0, 12000.0), np.zeros(2), 0.0)


def test_a_decimal_lod_is_that_lod_alone():
    from scenes.cityjson import _pick_geometry

    obj = {"geometry": [{"lod": "1.2", "type": "Solid"}, {"lod": "1.3", "type": "Solid"}, {"lod": "2.2", "type": "Solid"}]}
    assert [g["lod"] for g in _pick_geometry(obj, "1.2")] == ["1.2"]
    assert [g["lod"] for g in _pick_geometry(obj, "1.3")] == ["1.3"]
    assert [g["lod"] for g in _pick_geometry(obj, "1")] == ["1.2", "1.3"]
    assert [g["lod"] for g in _pick_geometry(obj, None)] == ["2.2"]


def test_a_photograph_written_beside_the_flight_fails_the_flight_not_silently(tmp_path, monkeypatch):
    """Photographs are written by a thread beside the flight: a failed write surfaces at the next photographs or
    at the tables, and the tables are never written over images that are not on disk."""
    from types import SimpleNamespace

    import sim.recorder as recorder

    calls = []

    def failing(path, bgr):
        calls.append(path.name)
        if path.name == Path(recorder.FlightFiles.image_name(1)).name:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, bgr)

    real = recorder.write_image
    monkeypatch.setattr(recorder, "write_image", failing)
    rec = recorder.Recorder(tmp_path / "flight", 5.0)
    vp = SimpleNamespace(id=0, position=[0.0, 0.0, 10.0], yaw_deg=0.0, pitch_deg=-90.0)
    rgb = np.full((6, 8, 3), 9, np.uint8)
    with pytest.raises(OSError, match="No space left"):
        for _ in range(5):
            rec.photo(rgb, None, vp, np.zeros(3), np.eye(3), np.zeros(3), 0.0, 0.0, True)
        rec.write_tables()
    assert not rec.files.captures_json.exists()
    monkeypatch.undo()
    ok = recorder.Recorder(tmp_path / "flight2", 5.0)
    for _ in range(3):
        ok.photo(rgb, None, vp, np.zeros(3), np.eye(3), np.zeros(3), 0.0, 0.0, True)
    ok.write_tables()
    assert sorted(p.name for p in ok.files.images.iterdir()) == [f"{k:04d}.png" for k in range(3)]
    assert (cv2.imread(str(ok.dir / recorder.FlightFiles.image_name(2)))[..., 0] == 9).all()
