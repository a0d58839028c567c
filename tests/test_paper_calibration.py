"""The calibration check of issue 30 item 3 (bench.experiments.paper_real.calibration): which runs fail as the
paper's did, and the rank correlation of the mean F with the paper's Table 2."""

import pytest

from bench.experiments.paper_real import OVERLAPS, calibration, paper_f


def _row(overlap, seed, f, status="ok", surfaces="default"):
    return {"proxy": "box", "gsd_m": 0.015, "surfaces": surfaces, "overlap": overlap, "scene_seed": seed,
            "status": status, "fscore_0.1": f}


def test_the_papers_f_comes_from_its_precision_and_recall():
    assert paper_f("53-53") == pytest.approx(2 * 93.50 * 79.54 / (93.50 + 79.54) / 100)
    assert paper_f("45-45") == paper_f("66-8") == 0.0
    assert max(OVERLAPS, key=paper_f) == "66-66"


def test_a_study_that_fails_where_the_paper_failed_and_rises_with_it_passes():
    f = {"45-45": 0.40, "53-53": 0.80, "56-56": 0.82, "60-60": 0.83, "66-66": 0.85, "66-33": 0.78, "66-8": 0.5}
    rows = [_row(o, s, v - 0.01 * s) for o, v in f.items() for s in (0, 1)]
    rows += [_row("66-8", 2, 0.0, "aerial triangulation failed (9 of 88 images registered)"), _row("53-53", 2, 0.8)]
    (c,) = calibration(rows)
    assert c["paper_failures_reproduced"] == {"45-45": [True, True], "66-8": [True, True, True]}
    assert c["spearman_with_paper"] >= 0.7
    assert c["overlaps"]["66-8"]["fscore"][2] == 0.0                # a failed run scores nothing


def test_a_loss_under_ten_points_is_not_a_failure_and_a_missing_overlap_gives_no_correlation():
    rows = [_row("53-53", 0, 0.80), _row("45-45", 0, 0.72), _row("45-45", 0, 0.60, surfaces="clean")]
    by = {c["surfaces"]: c for c in calibration(rows)}
    assert by["default"]["paper_failures_reproduced"] == {"45-45": [False]}
    assert by["default"]["spearman_with_paper"] is None
    assert by["clean"]["paper_failures_reproduced"] == {"45-45": [False]}      # no 53-53 of its own to fall from


def test_keeping_stored_rows_replaces_only_the_runs_given_again():
    from bench.experiments.paper_real import merged

    stored = {"note": "at an older commit", "rows": [{"run": "a", "fscore_0.1": 0.3}, {"run": "b", "fscore_0.1": 0.6},
                                                     {"run": "c", "fscore_0.1": 0.7, "note": "older still"}]}
    rows = merged(stored, [{"run": "b", "fscore_0.1": 0.65}, {"run": "d", "fscore_0.1": 0.1}], "now")
    assert [(r["run"], r["fscore_0.1"], r["note"]) for r in rows] == [
        ("a", 0.3, "at an older commit"), ("c", 0.7, "older still"), ("b", 0.65, "now"), ("d", 0.1, "now")]


def _run(tmp_path, name, side, views, scene="s1", flown=True):
    import json

    run = tmp_path / name
    run.mkdir()
    (run / "plan.json").write_text(json.dumps({"overlap": {"forward": 0.66, "side": side}, "viewpoints": views,
                                               "gsd_m": 0.015, "proxy": "box"}))
    (run / "stages.json").write_text(json.dumps({"stages": {"scene": {"outputs": {"scene": scene},
                                                                      "settings": {"seed": 0}}}}))
    if flown:
        (run / "metrics.json").write_text(json.dumps({"status": "ok", "fscore": {"0.1": 0.7}, "n_images": 2}))
    return run


def test_rereading_takes_the_kept_runs_from_their_folders_where_they_still_exist(tmp_path):
    from bench.experiments.paper_real import reread

    here = _run(tmp_path, "f66-8", 0.08, [{"position": [0, 0, 30]}])
    stored = {"note": "old", "runs": [str(here), str(tmp_path / "gone")],
              "rows": [{"run": "f66-8", "fscore_0.1": 0.1, "note": "its own"}, {"run": "gone", "fscore_0.1": 0.2}]}
    rows = reread(stored)["rows"]
    assert (rows[0]["fscore_0.1"], rows[0]["note"], rows[0]["overlap"]) == (0.7, "its own", "66-8")
    assert rows[1] == {"run": "gone", "fscore_0.1": 0.2}


def test_a_plan_only_run_takes_the_flight_of_the_run_with_the_same_views_and_scene_only(tmp_path):
    from bench.experiments.paper_real import row

    views = [{"position": [0, 0, 30]}, {"position": [10, 0, 30]}]
    flown = _run(tmp_path, "f66-8", 0.08, views)
    same = _run(tmp_path, "p66-33", 0.33, views, flown=False)
    moved = _run(tmp_path, "p66-20", 0.20, views[:1], flown=False)
    other_scene = _run(tmp_path, "q66-33", 0.33, views, scene="s2", flown=False)
    runs = [flown, same, moved, other_scene]
    r = row(same, runs)
    assert (r["flown_as"], r["overlap"], r["fscore_0.1"], r["paper_images"]) == ("f66-8", "66-33", 0.7, 80)
    assert "flown_as" not in row(moved, runs) and row(moved, runs)["fscore_0.1"] is None
    assert "flown_as" not in row(other_scene, runs)


def test_the_study_wall_clock_runs_from_the_first_start_to_the_last_end_and_needs_every_time():
    from bench.experiments.paper_real import _span, study_wall_s

    a = _span({"scene": {"finished": "2026-12-24T10:00:10", "seconds": 10.0},
               "evaluate": {"finished": "2026-12-24T10:30:00", "seconds": 5.0}})
    b = _span({"scene": {"finished": "2026-12-24T10:05:00", "seconds": 20.0},
               "evaluate": {"finished": "2026-12-24T11:00:00", "seconds": 5.0}})
    assert a == {"started": "2026-12-24T10:00:00", "ended": "2026-12-24T10:30:00"}
    assert study_wall_s([a, b]) == 3600.0
    assert study_wall_s([a, {"started": None, "ended": None}]) is None and study_wall_s([]) is None


def test_the_study_wall_clock_is_given_per_seed_that_has_every_overlap():
    from bench.experiments.paper_real import _speed_rows, group_key

    def r(ov, seed, start, end):
        return {"proxy": "box", "gsd_m": 0.015, "surfaces": "default", "lens": "p4rtk_2018", "sfm_camera": "OPENCV",
                "overlap": ov, "scene_seed": seed, "n_images": 10, "started": start, "ended": end,
                "stage_s": {"fly": 20.0, "reconstruct": 40.0, "evaluate": 5.0}}

    rows = [r(ov, 0, "2026-12-24T10:00:00", "2026-12-24T10:30:00") for ov in OVERLAPS]
    rows += [r(ov, 1, "2026-12-24T11:00:00", "2026-12-24T13:30:00") for ov in OVERLAPS]
    rows += [r(ov, 2, "2026-12-24T14:00:00", "2026-12-24T14:10:00") for ov in OVERLAPS[:3]]    # seed 2 unfinished
    c = {"proxy": "box", "gsd_m": 0.015, "surfaces": "default", "lens": "p4rtk_2018", "sfm_camera": "OPENCV"}
    assert group_key(rows[0]) == group_key(c)
    got = _speed_rows(c, rows)
    assert [g[1].split("seed ")[1].split(":")[0] for g in got] == ["0", "1"]
    assert got[0][3].startswith("0.50 h for 70 photographs") and got[0][4] == "yes" and got[1][4] == "**no**"


def _sweep_run(root, name, plan, photos, f, finished="2026-12-24T10:00:00"):
    import json

    run = root / name
    (run / "flight" / "images").mkdir(parents=True)
    (run / "plan.json").write_text(plan)
    (run / "flight" / "captures.json").write_text("[]")
    for k, data in enumerate(photos):
        (run / "flight" / "images" / f"{k:04d}.png").write_bytes(data)
    (run / "metrics.json").write_text(json.dumps({"status": "ok", "n_registered": len(photos),
                                                  "fscore": {"0.1": f}, "precision": {"0.1": f}, "recall": {"0.1": f}}))
    (run / "stages.json").write_text(json.dumps({"stages": {"fly": {"finished": finished, "seconds": 60.0}}}))


def test_a_repeated_sweep_says_which_runs_are_the_same_and_how_far_their_scores_are(tmp_path):
    from bench.experiments.sweep_repeat import compare, spread

    a, b = tmp_path / "pool", tmp_path / "ray"
    _sweep_run(a, "r1", "{}", [b"x", b"y"], 0.70)
    _sweep_run(b, "r1", "{}", [b"x", b"y"], 0.72)
    _sweep_run(a, "r2", "{}", [b"x", b"y"], 0.60)
    _sweep_run(b, "r2", "{}", [b"x", b"z"], 0.60)                 # one photograph differs
    _sweep_run(a, "r3", '{"a": 1}', [b"x"], 0.50)
    _sweep_run(b, "r3", '{"a": 2}', [b"x"], 0.50)
    same, other, replanned = (compare(a / n, b / n) for n in ("r1", "r2", "r3"))
    assert same["plan_identical"] and same["photographs_identical"]
    assert same["fscore_difference"] == pytest.approx(0.02)
    assert other["plan_identical"] and not other["photographs_identical"]
    assert not replanned["plan_identical"] and replanned["photographs_identical"]
    s = spread([0.02, -0.02, 0.0])
    assert s["mean"] == pytest.approx(0.0) and s["sd"] == pytest.approx(0.02)
    assert s["one_run_sd"] == pytest.approx(0.02 / 2 ** 0.5) and s["max_abs"] == pytest.approx(0.02)
    assert spread([0.01]) == {"n": 1}
