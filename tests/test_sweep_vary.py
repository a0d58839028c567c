"""`sgpg sweep --vary PATH=V1,V2,...`: any config field swept, values parsed by the field's own parser, the
product of several --vary with the named axes."""

import csv
from pathlib import Path

import pytest

from eval.config import RunConfig
from eval.experiments.sweep import expand, parse_list, parse_vary
from sgpg.errors import InputError
from sgpg.options import get_path


def test_values_are_parsed_and_checked_by_the_fields_own_parser():
    base = RunConfig()
    assert parse_vary("plan.planner.route.iterations=3,5", base) == ("plan.planner.route.iterations", ["3", "5"])
    assert parse_vary("flight.realism.wind_ms=0,0,0;3,1,0", base)[1] == ["0,0,0", "3,1,0"]
    for bad, says in [("plan.planner.route.iterations=3,x", "expected int"), ("plan.planner.nope=1,2", "no option"),
                      ("plan.planner.planner=sgpg,best", "must be one of"), ("plan.planner.share.lam=", "no values"),
                      ("iterations", "PATH=V1"), ("plan.planner.route.iterations=3,3", "twice")]:
        with pytest.raises(InputError, match=says):
            parse_vary(bad, base)


def test_several_vary_and_the_named_axes_give_their_product():
    base = RunConfig()
    varies = [parse_vary("plan.planner.share.lam=0.3,0.9", base), parse_vary("plan.planner.route.iterations=3,5", base)]
    runs = expand(base, {"planner": parse_list("sgpg,sgpg-share", "planner")}, varies)
    assert len(runs) == 8 and len({n for n, _ in runs}) == 8
    got = {(get_path(c, "plan.planner.planner"), get_path(c, "plan.planner.share.lam"),
            get_path(c, "plan.planner.route.iterations")) for _, c in runs}
    assert got == {(p, lam, it) for p in ("sgpg", "sgpg-share") for lam in (0.3, 0.9) for it in (3, 5)}
    assert "sgpg_lam0.3_iterations3" in {n for n, _ in runs}
    with pytest.raises(InputError, match="also swept"):
        expand(base, {"planner": ["sgpg"]}, [("plan.planner.planner", ["sgpg"])])


def test_a_planning_sweep_over_a_config_path_writes_its_column(tmp_path, mini_scene, capsys):
    from eval.cli import main

    out = tmp_path / "sweep"
    rc = main(["-q", "sweep", "--scene", str(mini_scene), "--planner", "sgpg-v1", "--proxy", "box", "--gsd", "0.05",
               "--until", "plan", "--workers", "1", "--out", str(out),
               "--vary", "plan.planner.geometry.primitives.point_max_m2=1,4"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert [r["plan.planner.geometry.primitives.point_max_m2"] for r in rows] == ["1.0", "4.0"]
    assert all(r["status"] == "ok (until plan)" for r in rows)
    assert rows[0]["n_images"] != "" and (out / rows[0]["name"] / "plan.json").is_file()


SPECS = sorted((Path(__file__).resolve().parents[1] / "bench" / "experiments" / "specs").glob("*.toml"))


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_every_experiment_spec_reads_and_expands(path):
    from eval.experiments.sweep import expand_spec, read_spec

    spec = read_spec(path)
    runs = expand_spec(spec)
    want = {"overlap_zhlp_2cm": 7, "town_fronts_grids": 3, "town_fronts_planners": 3, "share_default": 4, "share_lam": 3,
            "energy": 4, "sensitivity_ablated": 9, "sensitivity_again": 3, "global_views": 3, "stops": 4,
            "file_flights": 2, "planners_replicated": 20, "georef_bias": 4, "lens": 20, "lever_arm": 3, "georef_gcp": 4, "predictor_planners": 8, "predictor_overlaps": 4, "town_replicated": 10, "surfaces_replicated": 9, "georef_replicated": 15, "lever_arm_replicated": 10,
            "paper_real": 7, "table7_real": 6, "georef_gcp_replicated": 20}
    assert len(runs) == want[spec.name] and spec.description


def _spec_sweep(tmp_path, text: str):
    """A spec of `text` written and swept (one worker) into tmp_path/sweep: (spec path, out, sweep.csv rows)."""
    from eval.cli import main

    spec, out = tmp_path / "spec.toml", tmp_path / "sweep"
    spec.write_text(text)
    assert main(["-q", "sweep", "--spec", str(spec), "--workers", "1", "--out", str(out)]) == 0
    return spec, out, list(csv.DictReader(open(out / "sweep.csv")))


def test_a_spec_runs_through_the_command_line_and_refuses_what_it_does_not_know(tmp_path, mini_scene):
    from eval.cli import main

    spec, out, rows = _spec_sweep(tmp_path, f'name = "tiny"\nuntil = "plan"\n[sweep]\nscene = ["{mini_scene}"]\n'
                                  'planner = ["sgpg-v1", "nadir"]\nproxy = ["box"]\ngsd = [0.05]\n[set]\n'
                                  '"plan.planner.route.iterations" = 3\n')
    assert [r["planner"] for r in rows] == ["sgpg-v1", "nadir"] and all(r["status"] == "ok (until plan)" for r in rows)
    assert main(["-q", "sweep", "--spec", str(spec), "--planner", "sgpg", "--out", str(out)]) == 2     # axis twice
    bad = tmp_path / "bad.toml"
    for text in ('nme = "x"\n', "[sweep\n", '[sweep]\nplanes = ["sgpg"]\n'):
        bad.write_text(text)
        assert main(["-q", "sweep", "--spec", str(bad), "--out", str(out)]) == 2
    assert main(["-q", "sweep", "--spec", str(tmp_path / "none.toml"), "--out", str(out)]) == 2


def test_a_bench_runs_its_spec_through_the_sweep_machinery(tmp_path, mini_scene, monkeypatch):
    import bench.common as common

    (tmp_path / "specs").mkdir()
    (tmp_path / "specs" / "tiny.toml").write_text(
        f'name = "tiny"\nuntil = "plan"\n[sweep]\nscene = ["{mini_scene}"]\nplanner = ["sgpg-v1"]\nproxy = ["box"]\n'
        'gsd = [0.05]\n[vary]\n"plan.planner.route.iterations" = [2, 3]\n')
    monkeypatch.setattr(common, "SPECS", tmp_path / "specs")
    got = common.run_spec("tiny", tmp_path / "out", workers=1)
    assert [r["plan.planner.route.iterations"] for _, _, r in got] == [2, 3]
    assert all((folder / "plan.json").is_file() and r["status"] == "ok (until plan)" for _, folder, r in got)


def test_zipped_axes_pair_their_values_instead_of_crossing_them():
    base = RunConfig()
    lists = {"planner": parse_list("sgpg-share,oblique", "planner"), "gsd": parse_list("0.03,0.02", "gsd"),
             "overlap": parse_list("53,60", "overlap")}
    runs = expand(base, lists, zipped=("planner", "gsd"))
    got = [(get_path(c, "plan.planner.planner"), get_path(c, "plan.planner.geometry.gsd_m"),
            get_path(c, "plan.planner.geometry.forward")) for _, c in runs]
    assert got == [("sgpg-share", 0.03, 0.53), ("sgpg-share", 0.03, 0.6), ("oblique", 0.02, 0.53), ("oblique", 0.02, 0.6)]
    assert [n for n, _ in runs][0] == "sgpg-share_gsd0.03_ov53-53"
    assert len(expand(base, lists)) == 8
    with pytest.raises(InputError, match="as many values"):
        expand(base, lists | {"gsd": [0.03]}, zipped=("planner", "gsd"))
    with pytest.raises(InputError, match="two or more swept axes"):
        expand(base, lists, zipped=("planner", "scene"))


def test_a_spec_zips_its_axes_through_the_command_line(tmp_path, mini_scene):
    from eval.cli import main

    spec, out, rows = _spec_sweep(tmp_path, f'name = "zipped"\nuntil = "plan"\nzip = ["planner", "gsd"]\n[sweep]\n'
                                  f'scene = ["{mini_scene}"]\nplanner = ["sgpg-v1", "nadir"]\nproxy = ["box"]\n'
                                  'gsd = [0.05, 0.08]\n')
    assert [(r["planner"], float(r["gsd_m"])) for r in rows] == [("sgpg-v1", 0.05), ("nadir", 0.08)]
    spec.write_text(spec.read_text().replace('zip = ["planner", "gsd"]', 'zip = "planner"'))
    assert main(["-q", "sweep", "--spec", str(spec), "--out", str(out)]) == 2
