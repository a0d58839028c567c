import json
import os
from pathlib import Path

import numpy as np
import pytest

from eval.config import RunConfig
from eval.experiments.regress import make_baseline, regress
from eval.experiments.sweep import expand, markdown_table, parse_list, row
from eval.pipeline.harness import run_all
from sgpg.errors import InputError, SgpgError
from sgpg.options import set_path


def _cfg(**kw) -> RunConfig:
    """A RunConfig from short names: scene, gsd, proxy, planner, forward, side, rerun."""
    paths = {"scene": "scene.source", "gsd": "plan.planner.geometry.gsd_m", "proxy": "plan.planner.proxy",
             "planner": "plan.planner.planner", "forward": "plan.planner.geometry.forward",
             "side": "plan.planner.geometry.side", "rerun": "evaluate.recording"}
    cfg = RunConfig()
    for k, v in kw.items():
        cfg = set_path(cfg, paths[k], v)
    return cfg


def test_sweep_grammar():
    assert parse_list("45,53,0.6,66-33,66-8", "overlap") == [(0.45, 0.45), (0.53, 0.53), (0.6, 0.6), (0.66, 0.33), (0.66, 0.08)]
    assert parse_list("sgpg,oblique", "planner") == ["sgpg", "oblique"]
    assert parse_list("sgpg-v1,nadir", "planner") == ["sgpg-v1", "nadir"]
    assert parse_list("0.02, 0.03", "gsd") == [0.02, 0.03]
    for text, kind in (("45-", "overlap"), ("120", "overlap"), ("magic", "planner"), ("-1", "gsd"), ("", "proxy")):
        with pytest.raises(InputError):
            parse_list(text, kind)
    runs = expand(_cfg(scene="zhlp"), {"overlap": parse_list("45,66-33", "overlap"),
                                       "planner": ["sgpg", "oblique"]})
    assert len(runs) == 4
    names = [n for n, _ in runs]
    assert "sgpg_ov66-33" in names and len(set(names)) == 4
    cfg = dict(runs)["oblique_ov66-33"]
    pc = cfg.plan.planner
    assert (pc.planner, pc.geometry.forward, pc.geometry.side) == ("oblique", 0.66, 0.33)


def _metrics(f=0.8, imgs=9, energy=1e5, status="ok"):
    """Metrics whose F is the harmonic mean of its precision (0.95) and recall, as evaluation writes them."""
    p = 0.95
    r = f * p / (2 * p - f)
    return {"status": status, "fscore": {"0.1": f}, "precision": {"0.1": p}, "recall": {"0.1": r},
            "n_registered": imgs, "n_images": imgs,
            "plan": {"reconstructable_fraction": 0.99, "path_length_m": 900.0, "flight_time_s": 400.0, "energy_j": energy}}


@pytest.fixture()
def forge(tmp_path, mini_scene, mini_plan):
    """forge(name, metrics) -> a run folder that sgpg could have made (tests/runs.py)."""
    from tests.runs import forged_run

    return lambda name, m: forged_run(tmp_path / name, m, mini_plan[0].record, mini_scene).root


def _baseline(tmp_path, forge, m=None) -> Path:
    base = tmp_path / "baseline.json"
    assert regress(base, forge("base", m or _metrics()), update=True)[0]
    return base


@pytest.mark.parametrize("case, expect", [("better", True), ("equal", True), ("worse_quality", False),
                                          ("worse_cost", False), ("failed", False)])
def test_regress_verdicts(tmp_path, forge, case, expect):
    base = _baseline(tmp_path, forge)
    m = {"better": _metrics(f=0.85, energy=0.9e5), "equal": _metrics(), "worse_quality": _metrics(f=0.70),
         "worse_cost": _metrics(energy=1.2e5), "failed": _metrics(status="aerial triangulation failed")}[case]
    run = forge("run", m)
    ok, text = regress(base, run)
    assert ok is expect and "fscore.0.1" in text and "NOT VERIFIED" not in text
    from eval.cli import main

    assert main(["regress", "--baseline", str(base), "--run", str(run)]) == (0 if expect else 1)


def test_regress_update_and_missing(tmp_path, forge):
    run = forge("run", _metrics())
    base = tmp_path / "b" / "mini.json"
    with pytest.raises(InputError, match="--update"):
        regress(base, run)
    ok, _ = regress(base, run, update=True)
    doc = json.loads(base.read_text())
    assert ok and doc["metrics"]["fscore.0.1"]["value"] == 0.8
    assert doc["run"] == {"scene": "mini", "planner": "sgpg", "proxy": "inter", "camera": "p4rtk_sim", "gsd_m": 0.03}
    assert regress(base, run)[0]


def _tamper(run: Path, how: str) -> None:
    if how == "hand-set F":
        m = json.loads((run / "metrics.json").read_text())
        m["fscore"]["0.1"] = 0.999
        (run / "metrics.json").write_text(json.dumps(m))
    elif how == "truncated plan":
        (run / "plan.json").write_text((run / "plan.json").read_text()[:-200] + "\n")
    elif how == "image missing":
        (run / "flight" / "images" / "0003.png").unlink()
    elif how == "broken ledger":
        (run / "stages.json").write_text("{broken")
    elif how == "another scene":
        (run / "scene").unlink()
        (run / "scene").mkdir()
        (run / "scene" / "scene.json").write_text(json.dumps({"name": "zhlp", "proxies": {}}))


@pytest.mark.parametrize("how", ["hand-set F", "image missing", "broken ledger"])
def test_the_gate_verifies_the_run_before_it_judges(tmp_path, forge, capsys, how):
    from eval.cli import main

    base = _baseline(tmp_path, forge)
    run = forge("run", _metrics())
    assert regress(base, run)[0]
    _tamper(run, how)
    ok, text = regress(base, run)
    assert not ok and "NOT VERIFIED" in text, text
    assert main(["-q", "regress", "--baseline", str(base), "--run", str(run)]) == 1
    capsys.readouterr()
    with pytest.raises(InputError, match="cannot be verified"):
        regress(tmp_path / "fresh.json", run, update=True)


@pytest.mark.parametrize("how", ["truncated plan", "another scene"])
def test_a_run_that_no_longer_reads_is_refused_in_one_line(tmp_path, forge, how):
    base = _baseline(tmp_path, forge)
    run = forge("run", _metrics())
    _tamper(run, how)
    with pytest.raises(InputError, match="plan.json|another run"):
        regress(base, run)


def test_a_baseline_of_another_run_is_refused(tmp_path, forge, capsys):
    from eval.cli import main

    base = _baseline(tmp_path, forge)
    doc = json.loads(base.read_text())
    doc["run"]["planner"] = "sgpg-share"
    base.write_text(json.dumps(doc))
    assert main(["-q", "regress", "--baseline", str(base), "--run", str(forge("run", _metrics()))]) == 2
    assert "a baseline of another run: planner 'sgpg-share' (the run's: 'sgpg')" in capsys.readouterr().err
    del doc["run"]
    base.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="records no run identity"):
        regress(base, forge("run2", _metrics()))


def test_update_refuses_a_failed_run(tmp_path, forge):
    with pytest.raises(InputError, match="did not succeed"):
        regress(tmp_path / "b.json", forge("run", _metrics(status="aerial triangulation failed (0 of 9)")), update=True)
    assert not (tmp_path / "b.json").exists()


def test_the_gate_judges_no_wall_clock_time(tmp_path, forge):
    """A baseline is made of deterministic quantities only, and one that lists a time is refused in one line."""
    made = make_baseline(_metrics(), "mini")["metrics"]
    assert "plan.planning_time_s" not in made and not [k for k in made if "seconds" in k]
    base = tmp_path / "timed.json"
    base.write_text(json.dumps({"name": "mini", "metrics": {"plan.planning_time_s": {
        "value": 1.4, "direction": "cost", "abs": 5.0, "rel": 1.0}}}))
    run = forge("run", _metrics())
    with pytest.raises(InputError, match="wall-clock time"):
        regress(base, run)
    from eval.cli import main

    assert main(["regress", "--baseline", str(base), "--run", str(run)]) == 2


def test_regress_update_keeps_a_baselines_own_metrics_and_tolerances(tmp_path, forge):
    run = forge("run", _metrics(f=0.9))
    base = tmp_path / "quality.json"
    quality = {"name": "mini_quality", "note": "quality alone",
               "metrics": {"fscore.0.1": {"value": 0.8, "direction": "quality", "abs": 0.005, "rel": 0.0}}}
    base.write_text(json.dumps(quality))
    assert regress(base, run, update=True)[0]
    doc = json.loads(base.read_text())
    assert doc["metrics"] == {"fscore.0.1": {**quality["metrics"]["fscore.0.1"], "value": 0.9}}
    assert doc["note"] == "quality alone" and doc["run"]["scene"] == "mini"


def test_markdown_table_from_rows():
    rows = [row("ov53", _cfg(scene="zhlp", forward=0.53, side=0.53), _metrics()),
            row("ov45", _cfg(scene="zhlp", forward=0.45, side=0.45), {"status": "aerial triangulation failed",
                                                                      "plan": {}})]
    md = markdown_table(rows)
    lines = md.strip().splitlines()
    assert lines[0].startswith("| run | overlap | #imgs") and len(lines) == 4
    assert "| ov53 | 53-53% | 9 | 99.00 | 95.00 |" in md
    assert "aerial triangulation failed" in lines[3]
    assert all(l.count("|") == lines[0].count("|") for l in lines)


def test_planning_only_sweep_over_overlaps(tmp_path, mini_scene):
    """`sgpg sweep --until plan`: real plans of every combination, a table and plots, no flight."""
    from eval.experiments.sweep import run_sweep

    base = _cfg(scene=str(mini_scene), gsd=0.05, proxy="box", planner="sgpg-v1")
    runs = expand(base, {"overlap": [(0.45, 0.45), (0.66, 0.66)]})
    rows = run_sweep(tmp_path / "sw", runs, workers=1, until="plan")
    assert [r["status"] for r in rows] == ["ok (until plan)"] * 2
    low, high = rows
    assert 0 < low["n_images"] < high["n_images"] and low["reconstructable"] <= high["reconstructable"]
    assert not (tmp_path / "sw" / runs[0][0] / "flight").exists()
    md = (tmp_path / "sw" / "sweep.md").read_text()
    assert "| 45-45% |" in md and "| 66-66% |" in md
    assert (tmp_path / "sw" / "sweep.csv").is_file() and list((tmp_path / "sw").glob("sweep_*.png"))


def test_resume_skips_finished_stages(tmp_path):
    cfg = _cfg(scene="mini", gsd=0.05, proxy="box")
    r1 = run_all(tmp_path / "run", cfg, until="plan")
    assert r1.skipped == []
    plan_bytes = (tmp_path / "run" / "plan.json").read_bytes()
    r2 = run_all(tmp_path / "run", cfg, until="plan")
    assert r2.skipped == ["scene", "plan"]
    # the proxy changes on disk: the scene no longer matches its record and is regenerated (same bytes),
    # after which the plan's inputs match again
    proxy = tmp_path / "run" / "scene" / "proxy_box.obj"
    proxy.write_text(proxy.read_text() + "\n# touched\n")
    r3 = run_all(tmp_path / "run", cfg, until="plan")
    assert r3.skipped == ["plan"] and "# touched" not in proxy.read_text()
    assert (tmp_path / "run" / "plan.json").read_bytes() == plan_bytes
    # another setting: the plan is redone, the scene is not
    r4 = run_all(tmp_path / "run", _cfg(scene="mini", gsd=0.06, proxy="box"), until="plan")
    assert r4.skipped == ["scene"] and (tmp_path / "run" / "plan.json").read_bytes() != plan_bytes
    # a hand-edited output is never trusted
    plan = tmp_path / "run" / "plan.json"
    plan.write_text(plan.read_text().replace('"planner": ', '"planner":  '))
    r5 = run_all(tmp_path / "run", _cfg(scene="mini", gsd=0.06, proxy="box"), until="plan")
    assert r5.skipped == ["scene"]


def test_a_stage_records_its_code_and_a_resume_under_other_code_warns_but_keeps_it(tmp_path, caplog):
    from eval.pipeline.provenance import code_version

    cfg = _cfg(scene="mini", gsd=0.05, proxy="box")
    run_all(tmp_path / "run", cfg, until="plan")
    ledger = tmp_path / "run" / "stages.json"
    doc = json.loads(ledger.read_text())
    assert {e["code"] for e in doc["stages"].values()} == {code_version()} and code_version().startswith("0.")
    doc["stages"]["scene"]["code"] = "0.0.1+gdeadbeef"
    ledger.write_text(json.dumps(doc))
    with caplog.at_level("WARNING"):
        r = run_all(tmp_path / "run", cfg, until="plan")
    assert r.skipped == ["scene", "plan"]
    said = [m.getMessage() for m in caplog.records if "was made by" in m.getMessage()]
    assert len(said) == 1 and "stage scene was made by sgpg 0.0.1+gdeadbeef" in said[0]


def test_a_folder_made_before_an_option_existed_resumes_unless_the_option_is_set(tmp_path):
    """An option added to the code later (its record lacks it) at its neutral None is no change; set, it is."""
    cfg = _cfg(scene="mini", gsd=0.05, proxy="box")
    run_all(tmp_path / "run", cfg, until="plan")
    ledger = tmp_path / "run" / "stages.json"
    doc = json.loads(ledger.read_text())
    for entry in doc["stages"].values():           # as recorded by code without scene.paint_contrast
        entry["config"] = "0" * 64
    doc["stages"]["scene"]["settings"].pop("paint_contrast")
    ledger.write_text(json.dumps(doc))
    assert run_all(tmp_path / "run", cfg, until="plan").skipped == ["scene", "plan"]
    doc["stages"]["scene"]["settings"]["surfaces"] = "hard"       # a setting that differs still redoes the stage
    ledger.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="setting surfaces 'hard' -> 'clean'"):
        run_all(tmp_path / "run", cfg, until="plan")


def test_the_code_version_outside_a_git_checkout_is_the_package_version(tmp_path, monkeypatch):
    import sgpg
    from eval.pipeline import provenance

    monkeypatch.setattr(provenance, "ROOT", tmp_path)
    provenance.code_version.cache_clear()
    try:
        assert provenance.code_version() == sgpg.__version__
    finally:
        provenance.code_version.cache_clear()


def test_failed_stage_keeps_earlier_outputs(tmp_path):
    cfg = _cfg(scene="mini", gsd=0.5)          # 386 m shooting distance: over the altitude limit
    with pytest.raises(SgpgError, match="altitude limit"):
        run_all(tmp_path / "run", cfg)
    run = tmp_path / "run"
    assert (run / "scene" / "scene.json").is_file()
    m = json.loads((run / "metrics.json").read_text())
    assert m["status"].startswith("failed at plan:") and "altitude" in m["status"]
    assert "plan" not in json.loads((run / "stages.json").read_text())["stages"]
    assert not (run / "plan.json").exists() and not list(run.glob(".staging-*"))


@pytest.mark.slow
def test_ray_sweep_on_a_local_cluster_matches_the_process_pool(tmp_path, mini_scene):
    """`--ray-address` against a Ray head this test starts (2 CPUs): a planning-only sweep gives the
    same rows as the process pool."""
    import shutil
    import socket
    import subprocess
    import sys

    from eval.experiments.sweep import run_sweep

    ray_cli = Path(sys.executable).with_name("ray")
    assert ray_cli.is_file(), "Ray is part of the test install (.[cluster])"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    import secrets

    # Ray 2.5x+ clusters require a token: one for this test, given to the head and to the driver
    token = secrets.token_hex(32)
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", RAY_AUTH_TOKEN=token)
    import tempfile

    ray_tmp = tempfile.mkdtemp(prefix="ray", dir="/tmp")         # short: Ray's socket paths must fit 107 bytes
    start = [str(ray_cli), "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
             "--disable-usage-stats", f"--temp-dir={ray_tmp}"]
    started = subprocess.run(start, env=env, capture_output=True, text=True, timeout=120)
    assert started.returncode == 0, started.stdout[-2000:] + started.stderr[-2000:]
    try:
        base = _cfg(scene=str(mini_scene), gsd=0.05, proxy="box", planner="sgpg-v1")
        runs = expand(base, {"overlap": [(0.45, 0.45), (0.66, 0.66)]})
        os.environ["RAY_AUTH_TOKEN"] = token
        on_ray = run_sweep(tmp_path / "ray_sweep", runs, until="plan", ray_address=f"127.0.0.1:{port}")
        local = run_sweep(tmp_path / "pool_sweep", runs, workers=2, until="plan")
    finally:
        os.environ.pop("RAY_AUTH_TOKEN", None)
        subprocess.run([str(ray_cli), "stop", "--force"], env=env, capture_output=True, timeout=120)
        shutil.rmtree(ray_tmp, ignore_errors=True)
    timeless = lambda rows: [{k: v for k, v in r.items() if k != "planning_s"} for r in rows]  # noqa: E731 (wall-clock)
    assert timeless(on_ray) == timeless(local) and all(r["planning_s"] > 0 for r in on_ray + local)
    for name, _ in runs:
        assert (tmp_path / "ray_sweep" / name / "plan.json").read_bytes() == \
               (tmp_path / "pool_sweep" / name / "plan.json").read_bytes()


def test_plan_json_holds_no_wall_clock_time_so_planning_again_keeps_the_flight(tmp_path, mini_scene):
    """Two plans of the same inputs are byte-identical without any flag; their times are in planning/timings.json."""
    from eval.cli import main
    from eval.pipeline.ledger import inputs_hash
    from sgpg.contract.paths import RunPaths

    args = ["-q", "plan", "--scene", str(mini_scene), "--gsd", "0.05", "--proxy", "box", "--planner", "sgpg-v1"]
    a, b = RunPaths(tmp_path / "a"), RunPaths(tmp_path / "b")
    assert main(args + ["--out", str(a.root)]) == 0 and main(args + ["--out", str(b.root)]) == 0
    assert a.plan_json.read_bytes() == b.plan_json.read_bytes()
    assert inputs_hash([a.plan_json]) == inputs_hash([b.plan_json])
    plan = json.loads(a.plan_json.read_text())
    assert "planning_time_s" not in plan["metrics"] and "stage_seconds" not in plan["diagnostics"]
    assert "seconds" not in plan["diagnostics"]["route"]
    times = json.loads(a.plan_timings.read_text())
    assert times["planning_time_s"] > 0 and times["stage_seconds"]["route_s"] > 0


def _replicated(tmp_path, forge, name: str, fs: list[float]) -> Path:
    """A sweep folder of replicates NAME_repK whose F values are fs (buildings F 2 pt below)."""
    sweep = tmp_path / name
    sweep.mkdir()
    for k, f in enumerate(fs):
        m = _metrics(f=f) | {"without_ground": {"fscore": {"0.1": f - 0.02}}}
        forge(f"{name}/mini_rep{k}", m)
    return sweep


def test_the_paired_gate_fails_a_real_drop_and_passes_the_noise(tmp_path, forge):
    """Replicate by replicate: a 1 pt drop on every seed fails; the same spread of values in another order
    (noise: the mean unchanged) and a significant but tiny drop pass; a baseline of other replicates is refused."""
    rng = np.random.default_rng(0)
    base_f = list(0.95 + rng.normal(0, 0.005, 6))
    base = tmp_path / "replicated.json"
    assert regress(base, _replicated(tmp_path, forge, "b", base_f), update=True)[0]
    doc = json.loads(base.read_text())
    assert set(doc["replicates"]["fscore.0.1"]["values"]) == {str(k) for k in range(6)} and doc["alpha"] == 0.05
    ok, text = regress(base, _replicated(tmp_path, forge, "drop", [f - 0.01 for f in base_f]))
    assert not ok and "WORSE" in text
    noisy = [f + e for f, e in zip(base_f, [0.004, -0.003, 0.002, -0.004, 0.003, -0.002])]
    assert regress(base, _replicated(tmp_path, forge, "noise", noisy))[0]
    assert regress(base, _replicated(tmp_path, forge, "tiny", [f - 0.002 for f in base_f]))[0]   # < 0.5 pt
    with pytest.raises(InputError, match="share 0 replicates|share 1 replicates"):
        regress(base, _replicated(tmp_path, forge, "one", [0.95]))
