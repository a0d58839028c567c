"""A site cut out of a larger city model with --bbox: the buildings around it are imported as obstacles (flown
around, not planned for, not scored), the flight stays inside the area where every obstacle is known, and
`sgpg check --against FILE` judges the plan against the whole source file."""

import json

import numpy as np
import pytest

from eval.cli import main
from sgpg.contract.records import CutArea
from sgpg.errors import PlanningError
from sgpg.route.flightpath import FlightPath
from sgpg.site.area import containment, in_targets
from tests.sites import city_grid, write_cityjson

LV95 = (2600000.0, 1200000.0)
SQUARE = np.array([[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0], [-50.0, 50.0]])


def test_containment_is_the_signed_distance_to_the_polygon_edge():
    c = containment(np.array([[0.0, 0.0, 5.0], [45.0, 0.0, 5.0], [0.0, 53.0, 5.0]]), SQUARE)
    assert c.worst == 2 and c.inside_m == pytest.approx(-3.0)
    assert not c.ok(2.0)
    inside = containment(np.array([[0.0, 0.0, 5.0], [47.5, 10.0, 5.0]]), SQUARE)
    assert inside.inside_m == pytest.approx(2.5) and inside.ok(2.0) and not inside.ok(3.0)
    t = np.array([[-10.0, -10.0], [10.0, 10.0]])
    assert in_targets(np.array([[10.4, 0.0], [10.6, 0.0], [0.0, -10.2]]), t).tolist() == [True, False, True]


def test_a_flight_leaving_the_imported_area_is_refused_naming_the_point():
    from sgpg.plan.planner import check_inside_imported

    area = CutArea(np.array([[-10.0, -10.0], [10.0, 10.0]]), SQUARE, 40.0)
    ok = FlightPath(np.array([[0.0, 0.0, 3.0], [30.0, 0.0, 20.0], [0.0, 0.0, 3.0]]), np.zeros(3), np.zeros(3),
                    np.array([False, True, False]), np.array([-1, 0, -1]))
    assert check_inside_imported(ok, area, 2.0) == pytest.approx(20.0)
    out = FlightPath(ok.points + [0.0, 0.0, 0.0], ok.yaw_deg, ok.pitch_deg, ok.photo, np.array([-1, 7, -1]))
    out.points[1, 0] = 51.5
    with pytest.raises(PlanningError, match=r"viewpoint 7 at \(51\.5, 0\.0\) is 1\.5 m outside it.*larger --reach"):
        check_inside_imported(out, area, 2.0)


def _city(tmp_path, extra: list | None = None):
    blocks = [dict(b, base=431.0) for b in city_grid()] + (extra or [])
    return write_cityjson(tmp_path / "city.city.json", blocks, origin=LV95)


BOX = f"{LV95[0] + 54},{LV95[1] + 54},{LV95[0] + 74},{LV95[1] + 74}"      # around the middle block of 5 x 5


@pytest.mark.slow
def test_cut_site_plans_its_own_targets_flies_clear_of_every_building_and_checks_against_the_file(tmp_path, capsys):
    city = _city(tmp_path)
    run = tmp_path / "run"
    assert main(["-q", "scene", "--from-mesh", str(city), "--bbox", BOX, "--out", str(run / "scene")]) == 0
    scene = json.loads((run / "scene" / "scene.json").read_text())
    assert scene["import"]["bbox"]["objects"] == 1 and scene["import"]["bbox"]["obstacles"] == 24
    assert main(["-q", "plan", "--scene", str(run / "scene"), "--gsd", "0.05", "--out", str(run)]) == 0
    plan = json.loads((run / "plan.json").read_text())
    t = np.array([scene["area"]["targets"]["min"], scene["area"]["targets"]["max"]])
    targets = np.array([v["target"] for v in plan["viewpoints"]])
    assert in_targets(targets, t).all()                              # no view is planned for a neighbour
    assert plan["diagnostics"]["geometry"]["obstacle_samples"] > 0
    assert plan["diagnostics"]["inside_imported_m"] >= 2.0
    capsys.readouterr()
    assert main(["check", "--run", str(run), "--against", str(city)]) == 0
    out = capsys.readouterr().out
    assert "plan clearance ok" in out and "litchi_s01.csv: closest" in out and "stays at least" in out
    # a building the cut did not hold, standing where the flight goes: the file check sees it
    vp = np.array(plan["viewpoints"][0]["position"])
    (tmp_path / "other").mkdir()
    at = vp[:2] + 64.0                      # the scene frame's origin is the file's centre, (64, 64) of the grid
    with_tower = _city(tmp_path / "other", extra=[{"id": "tower", "base": 431.0, "height": 60.0, "footprint": [
        (at[0] + dx, at[1] + dy) for dx, dy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]}])
    assert main(["check", "--run", str(run), "--against", str(with_tower)]) == 1


@pytest.mark.slow
def test_a_reach_too_short_for_the_flight_is_refused_in_one_line(tmp_path, capsys):
    city = _city(tmp_path)
    run = tmp_path / "run"
    assert main(["-q", "scene", "--from-mesh", str(city), "--bbox", BOX, "--reach", "20", "--out", str(run / "scene")]) == 0
    capsys.readouterr()
    assert main(["-q", "plan", "--scene", str(run / "scene"), "--gsd", "0.05", "--out", str(run)]) == 2
    err = [l for l in capsys.readouterr().err.splitlines() if not l.startswith("sgpg: WARNING")]
    assert len(err) == 1 and "leaves the imported area" in err[0] and "--reach 20 m" in err[0]
    assert not (run / "plan.json").exists()
