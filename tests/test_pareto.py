import csv
import json

import pytest

from eval.config import RunConfig
from eval.experiments import pareto
from eval.experiments.sweep import expand, flown, run_sweep
from sgpg.options import set_path


def test_front_keeps_only_runs_nothing_cheaper_beats():
    pts = [(100, 0.80), (150, 0.78), (200, 0.90), (200, 0.85), (300, 0.89), (400, 0.95), (None, 0.99), (50, None)]
    assert pareto.front(pts) == [(100, 0.80), (200, 0.90), (400, 0.95)]
    assert pareto.front([]) == []


def test_front_interpolates_linearly_and_never_extrapolates():
    fr = [(100, 0.80), (200, 0.90), (400, 0.95)]
    assert pareto.quality_at(fr, 150) == pytest.approx(0.85)
    assert pareto.quality_at(fr, 300) == pytest.approx(0.925)
    assert pareto.quality_at(fr, 400) == pytest.approx(0.95)
    assert pareto.quality_at(fr, 99) is None and pareto.quality_at(fr, 401) is None
    assert pareto.quality_at([(10, 0.5)], 10) == 0.5
    assert pareto.cost_to_reach(fr, 0.7) == 100            # the cheapest run already does
    assert pareto.cost_to_reach(fr, 0.85) == pytest.approx(150)
    assert pareto.cost_to_reach(fr, 0.96) is None


def _row(name, planner, n, f, e=None):
    from eval.experiments.sweep import COLUMNS

    return {**dict.fromkeys(COLUMNS), "name": name, "scene": "town", "proxy": "inter", "planner": planner,
            "forward": 0.53, "side": 0.53, "status": "ok", "n_images": n, "fscore_0.1": f, "reconstructable": 0.99,
            "energy_j": e}


def test_markdown_compares_planners_at_equal_cost():
    rows = [_row("a1", "sgpg", 200, 0.90, 4e5), _row("a2", "sgpg", 400, 0.94, 8e5),
            _row("b1", "oblique", 300, 0.70, 3e5), _row("b2", "oblique", 1000, 0.92, 9e5)]
    md = pareto.markdown(rows)
    assert "F-score at 0.1 m against images" in md and "energy as flown" not in md   # nothing was flown
    # at 300 images sgpg's front is halfway between its runs: 92%, the oblique grid's own run 70%
    assert "| 300 | 92.00 | 70.00 |" in md
    # oblique reaches sgpg's best (94%) never; sgpg reaches oblique's best (92%) at 300 images
    assert "| sgpg's best, 94.00% | 400 | - |" in md
    assert "| oblique's best, 92.00% | 300 | 1,000 |" in md


def test_planning_only_sweep_writes_the_fronts(tmp_path, mini_scene):
    base = set_path(set_path(set_path(RunConfig(), "scene.source", str(mini_scene)), "plan.planner.proxy", "box"),
                    "plan.planner.geometry.gsd_m", 0.05)
    runs = expand(base, {"planner": ["sgpg-v1", "oblique"], "overlap": [(0.45, 0.45), (0.66, 0.66), (0.8, 0.7)]})
    rows = run_sweep(tmp_path / "sw", runs, workers=1, until="plan")
    assert all(r["status"] == "ok (until plan)" for r in rows)
    out = tmp_path / "sw"
    assert (out / "sweep_pareto.png").stat().st_size > 10_000
    md = (out / "pareto.md").read_text()
    assert "reconstructable fraction (planner) against images" in md and "sgpg-v1 %" in md and "oblique %" in md
    table = list(csv.DictReader(open(out / "pareto.csv")))
    assert {t["group"] for t in table} == {"sgpg-v1", "oblique"} and {t["cost"] for t in table} == {"n_images", "energy_j"}
    for cost in ("n_images", "energy_j"):
        for group in ("sgpg-v1", "oblique"):
            mine = [(float(t["cost_value"]), float(t["quality_value"]), t["on_front"] == "True") for t in table
                    if t["cost"] == cost and t["group"] == group]
            assert len(mine) == 3 and any(f for *_, f in mine)
            for c, q, on in mine:       # a front run is dominated by no other run; an off-front run is
                beaten = any((c2, q2) != (c, q) and c2 <= c and q2 >= q for c2, q2, _ in mine)
                assert on != beaten, (cost, group, mine)


def test_flown_reads_the_flight_summary(tmp_path):
    assert flown(tmp_path) == {}
    (tmp_path / "flight").mkdir()
    from sgpg.contract.summaries import FlightSummary

    FlightSummary(status="ok", captures=9, planned=9, flight_time_s=741.0, energy_j=509e3, max_tracking_error_m=0.1,
                  mean_tracking_error_m=0.05, real_time_factor=4.0, render_fps=2.0).write(tmp_path / "flight" / "summary.json")
    assert flown(tmp_path) == {"flight_time_s": 741.0, "energy_j": 509e3}
    for damaged in ("{trunc", json.dumps({"flight_time_s": 741.0, "energy_j": 509e3})):    # truncated; keys missing
        (tmp_path / "flight" / "summary.json").write_text(damaged)
        assert flown(tmp_path) == {}


def test_pareto_command_joins_sweeps(tmp_path, capsys):
    from eval.cli import main
    from eval.experiments.sweep import write_outputs

    write_outputs(_folder(tmp_path / "a"), [_row("a1", "sgpg", 200, 0.90, 4e5), _row("b1", "oblique", 300, 0.70, 3e5)], [])
    write_outputs(_folder(tmp_path / "b"), [_row("b2", "oblique", 1000, 0.92, 9e5)], [])
    assert main(["pareto", "--sweep", str(tmp_path / "a"), "--sweep", str(tmp_path / "b"), "--out", str(tmp_path / "p")]) == 0
    md = (tmp_path / "p" / "pareto.md").read_text()
    assert "| oblique's best, 92.00% | - | 1,000 |" in md            # oblique's front spans both sweeps
    assert (tmp_path / "p" / "sweep_pareto.png").is_file()
    capsys.readouterr()
    assert main(["pareto", "--sweep", str(tmp_path / "nothing"), "--out", str(tmp_path / "p")]) == 2
    assert "holds no sweep.csv" in capsys.readouterr().err


def _folder(path):
    path.mkdir(parents=True)
    return path
