"""CI smoke: the whole pipeline on `mini` (about 1.5 minutes on 2 cores), gated by baselines/mini.json."""

import json
from pathlib import Path

import pytest

from eval.cli import main

BASELINE = Path(__file__).resolve().parents[1] / "baselines" / "mini.json"
SMOKE = ["run", "--scene", "mini", "--gsd", "0.05", "--rerun"]       # the command baselines/mini.json was made with


@pytest.mark.slow
def test_mini_end_to_end_against_baseline(tmp_path, capsys):
    run = tmp_path / "mini"
    assert main(["-q", *SMOKE, "--out", str(run)]) == 0
    for f in ("scene/scene.json", "plan.json", "mission/qgc_px4_s01.plan", "flight/captures.json", "recon/sparse/images.bin",
              "recon/dense.ply", "metrics.json", "report.md", "report.png", "run.rrd"):
        assert (run / f).exists(), f
    m = json.loads((run / "metrics.json").read_text())
    assert m["status"] == "ok" and m["n_registered"] == m["n_images"]
    capsys.readouterr()
    rc = main(["regress", "--baseline", str(BASELINE), "--run", str(run)])
    report = capsys.readouterr().out
    print(report)
    assert rc == 0, report
    # resuming a finished run skips every stage
    assert main(["-q", *SMOKE, "--out", str(run)]) == 0
    assert "skipped (up to date): scene, plan, fly, reconstruct, evaluate" in capsys.readouterr().out
