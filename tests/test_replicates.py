"""Replicated sweeps: every configuration over the same scene and flight seeds, intervals and paired
differences computed as a statistics package would."""

from __future__ import annotations

import numpy as np
import pytest

from eval.config import RunConfig
from eval.experiments.replicates import interval, markdown, paired, replicate, summarise
from sgpg.errors import InputError
from sgpg.options import get_path


def test_replicates_pair_the_seeds_across_configurations():
    runs = replicate([("a", RunConfig()), ("b", RunConfig())], 3, first_seed=5)
    assert [n for n, _ in runs] == ["a_rep0", "b_rep0", "a_rep1", "b_rep1", "a_rep2", "b_rep2"]
    seeds = [(get_path(c, "scene.seed"), get_path(c, "flight.seed")) for _, c in runs]
    assert seeds[0::2] == seeds[1::2] == [(5, 5), (6, 6), (7, 7)]
    with pytest.raises(InputError, match="at least 2"):
        replicate([("a", RunConfig())], 1)


def test_interval_and_paired_test_agree_with_scipy():
    from scipy import stats

    a = [0.951, 0.962, 0.948, 0.957, 0.960]
    b = [0.958, 0.969, 0.951, 0.966, 0.963]
    iv = interval(a)
    lo, hi = stats.t.interval(0.95, 4, loc=np.mean(a), scale=stats.sem(a))
    assert iv["n"] == 5 and iv["ci"] == pytest.approx([lo, hi])
    d = paired(dict(enumerate(a)), dict(enumerate(b)))
    assert d["mean"] == pytest.approx(np.mean(np.subtract(b, a)))
    assert d["p"] == pytest.approx(stats.ttest_rel(b, a).pvalue)
    assert d["excludes_zero"] == (d["ci"][0] > 0)
    # a difference inside the noise: the interval holds zero
    noisy = paired(dict(enumerate(a)), dict(enumerate([0.958, 0.955, 0.951, 0.952, 0.963])))
    assert not noisy["excludes_zero"] and noisy["ci"][0] < 0 < noisy["ci"][1]


def test_a_summary_pairs_by_replicate_and_drops_failed_ones():
    rows = []
    for cfg, base in (("sgpg", 0.95), ("share", 0.96)):
        for k in range(4):
            ok = not (cfg == "share" and k == 3)
            rows.append({"name": f"{cfg}_rep{k}", "status": "ok" if ok else "failed at fly: x",
                         "fscore_0.1": base + 0.001 * k, "precision_0.1": 0.9, "recall_0.1": 0.9,
                         "fscore_buildings_0.1": base - 0.02})
    s = summarise(rows)
    assert s["configs"]["share"]["fscore_0.1"]["n"] == 3 and s["configs"]["share"]["failed"] == 1
    p = s["pairs"][0]
    assert (p["a"], p["b"]) == ("sgpg", "share") and p["fscore_0.1"]["n"] == 3
    assert p["fscore_0.1"]["mean"] == pytest.approx(0.01) and p["fscore_0.1"]["excludes_zero"]
    assert "missing from n and from every pair they belong to: share: 1 of 4." in markdown(s)


def test_a_replicated_result_cut_short_at_one_seed_gives_its_difference_and_no_interval():
    from bench.summary import spec_rows

    rows = [{"name": f"{cfg}_rep0", "status": "ok", "fscore_0.1": f, "precision_0.1": 0.9, "recall_0.1": 0.9,
             "fscore_buildings_0.1": f - 0.1, "n_images": n} for cfg, f, n in (("town_sgpg-share", 0.42, 146),
                                                                                ("town_oblique", 0.50, 150))]
    s = summarise(rows) | {"runs_finished": 2, "runs_of_spec": 6}
    assert s["pairs"][0]["fscore_0.1"]["ci"] == [None, None]
    (row,) = spec_rows(lambda name: s if name == "table7_real" else None)
    assert row[0] == "table7_real" and "one seed (2 of the spec's 6 runs finished)" in row[1]
    assert row[3].startswith("+8.00 pt" if s["pairs"][0]["b"] == "town_oblique" else "-8.00 pt")
    assert row[4].startswith("no interval")
    assert "[-, -]" in markdown(s)                                  # the intervals shown as missing


def test_a_control_run_is_a_row_with_its_sfm_camera_and_lens_error(tmp_path):
    import json

    from bench.experiments.planners_replicated import control_row

    run = tmp_path / "again_FACTORY"
    run.mkdir()
    (run / "metrics.json").write_text(json.dumps({"status": "ok", "n_images": 146, "n_registered": 146,
                                                  "fscore": {"0.1": 0.54}, "precision": {"0.1": 0.52},
                                                  "recall": {"0.1": 0.56}, "calibration": None,
                                                  "without_ground": {"fscore": {"0.1": 0.55}}}))
    (run / "stages.json").write_text(json.dumps({"stages": {"reconstruct": {"settings": {"sfm": {"camera_model": "FACTORY"}}}}}))
    r = control_row(run)
    assert (r["run"], r["sfm_camera"], r["lens_error_px"], r["fscore_0.1"], r["fscore_buildings_0.1"]) == \
        ("again_FACTORY", "FACTORY", None, 0.54, 0.55)
