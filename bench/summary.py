"""The results table of bench/README.md and docs/RESULTS.md, from bench/results/*.json: each benchmark
module writes its own rows (`summary_rows(load)`, beside the code that writes its result), this module
only gathers them in order; results that experiment specs produce (bench/experiments/specs) have their
rows here. Missing results are left out; nothing here measures anything.

    python -m bench.summary          # rewrites the table in bench/README.md
"""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

from bench.common import RESULTS, ROOT, yes

HERE = Path(__file__).resolve().parent
SOURCES = ("bench.micro.geometry", "bench.micro.scaling", "bench.micro.heuristic", "bench.experiments.economy",
           "bench.micro.route", "bench.micro.sim", "bench.micro.void_rays", "bench.micro.cut_site", "bench.experiments.stops", "bench.experiments.file_flights", "bench.experiments.recon", "bench.experiments.speed",
           "bench.experiments.sensitivity", "bench.experiments.global_views", "bench.experiments.share",
           "bench.experiments.share_floor", "bench.micro.speed_steps", "bench.micro.lens_memory", "bench.micro.lens_fit", "bench.micro.surfaces_view", "bench.experiments.georef_bias",
           "bench.experiments.lens", "bench.experiments.plan_predictor",
           "bench.experiments.real_camera", "bench.experiments.paper_geometry", "bench.micro.frame_cost",
           "bench.experiments.paper_real", "bench.experiments.sweep_repeat")


def _load(name: str) -> dict | None:
    p = RESULTS / f"{name}.json"
    return json.loads(p.read_text()) if p.is_file() else None


def spec_rows(load) -> list[tuple[str, str, str, str, str]]:
    """Rows of the results that experiment specs produce (no script of their own)."""
    out = []
    study = load("overlap_zhlp_2cm")
    if study:
        rows = study["rows"]
        worker_min = sum(sum(r["stage_s"].values()) for r in rows) / 60
        out.append(("speed", "zhlp 2 cm overlap study (sgpg-v1, 7 overlaps, full pipeline, 2 workers)", "< 90 min",
                    f"{len(rows)} of 7 runs, {worker_min:.0f} worker-min (about {worker_min / 2:.0f} min 2 at a time); F "
                    f"{100 * min(r['fscore']['0.1'] for r in rows):.1f}-{100 * max(r['fscore']['0.1'] for r in rows):.1f}%, "
                    f"{sum(r['n_registered'] for r in rows)} of {sum(r['n_images'] for r in rows)} images registered",
                    yes(len(rows) == 7 and worker_min / 2 < 90)))
    for name in ("planners_replicated", "town_replicated", "surfaces_replicated", "georef_replicated",
                 "lever_arm_replicated", "georef_gcp_replicated", "table7_real"):
        rep = load(name)
        if not rep:
            continue
        mine = [pr for pr in rep["pairs"] if "sgpg-share" in pr["a"] or "sgpg-share" in pr["b"]] or rep["pairs"]
        for pr in mine:
            f, fb, im = pr["fscore_0.1"], pr["fscore_buildings_0.1"], pr.get("n_images") or {}
            if f.get("mean") is None or f["ci"][0] is None:        # fewer than two seeds finished: no interval
                out.append(_one_seed_row(name, pr, rep))
                continue
            images = (f"; images {im['mean']:+.1f} [{im['ci'][0]:+.1f}, {im['ci'][1]:+.1f}]" if im.get("mean") is not None
                      else "")
            out.append((name, f"{pr['b']} less {pr['a']}, F at 0.1 m, paired over {f['n']} scene and flight seeds "
                        f"(seeds 1-{f['n']})", "does the interval exclude 0?",
                        f"{100 * f['mean']:+.2f} pt [{100 * f['ci'][0]:+.2f}, {100 * f['ci'][1]:+.2f}], p {f['p']:.3f}; "
                        f"buildings only {100 * fb['mean']:+.2f} pt [{100 * fb['ci'][0]:+.2f}, {100 * fb['ci'][1]:+.2f}]"
                        + images, "yes" if f["excludes_zero"] else "no (inside the noise)"))
        if name == "planners_replicated":
            out += _rule_rows(rep)
    return out


def _one_seed_row(name: str, pr: dict, rep: dict) -> tuple[str, str, str, str, str]:
    """A pair of a replicated spec cut short at one seed (or none): its difference, with no interval."""
    f, fb, im = pr["fscore_0.1"], pr["fscore_buildings_0.1"], pr.get("n_images") or {}
    done = f" ({rep['runs_finished']} of the spec's {rep['runs_of_spec']} runs finished)" if "runs_finished" in rep else ""
    failed = [f"{c} failed {rep['configs'][c]['failed']} of {rep['configs'][c]['replicates']}" for c in (pr["a"], pr["b"])
              if rep.get("configs", {}).get(c, {}).get("failed")]
    cell = ("no seed with both runs scored" + (f" ({', '.join(failed)})" if failed else "") if f.get("mean") is None else
            f"{100 * f['mean']:+.2f} pt; buildings only {100 * fb['mean']:+.2f} pt"
            + (f"; images {im['mean']:+.0f}" if im.get("mean") is not None else ""))
    return (name, f"{pr['b']} less {pr['a']}, F at 0.1 m, one seed{done}", "does the interval exclude 0?", cell,
            "no interval (one seed: decides nothing)")


def _rule_rows(rep: dict) -> list[tuple[str, str, str, str, str]]:
    """The default-planner rule judged on the replicated pair, and the false-alarm rate of the single-run smoke
    gate (baselines/mini.json's F tolerance against the measured seed-to-seed spread of the default planner)."""
    from statistics import NormalDist

    out = []
    pair = next((p for p in rep["pairs"] if {p["a"], p["b"]} == {"mini_sgpg_gsd0.05", "mini_sgpg-share_gsd0.05"}), None)
    if pair:
        sign = 1 if pair["b"] == "mini_sgpg-share_gsd0.05" else -1
        f, im = pair["fscore_0.1"], pair["n_images"]
        lo = min(sign * f["ci"][0], sign * f["ci"][1])
        fewer = max(sign * im["ci"][0], sign * im["ci"][1]) < 0
        out.append(("planners_replicated", "the default-planner rule, paired over 5 seeds: sgpg-share flies fewer images "
                    "than sgpg (the interval below 0) and loses at most 0.5 pt of F (the 95% interval's lower bound)",
                    ">= -0.5 pt", f"lower bound {100 * lo:+.2f} pt; images {'fewer' if fewer else 'not shown fewer'}",
                    "yes" if (lo >= -0.005 and fewer) else "**no** (not shown)"))
    share = rep["configs"].get("mini_sgpg-share_gsd0.05")
    base = ROOT / "baselines" / "mini.json"
    if share and base.is_file():
        tol = json.loads(base.read_text())["metrics"]["fscore.0.1"]["abs"]
        sd = share["fscore_0.1"]["sd"] * 2 ** 0.5             # a new plan's run against the baseline's, both noisy
        rate = 1.0 - NormalDist().cdf(tol / sd)
        out.append(("planners_replicated", f"false-alarm rate of the single-run smoke gate (F may drop {100 * tol:g} pt; "
                    f"a changed plan re-rolls the seed-to-seed spread, sd {100 * share['fscore_0.1']['sd']:.2f} pt a run)",
                    "<= 5%", f"{100 * rate:.1f}%", yes(rate <= 0.05)))
    return out


def rows() -> list[tuple[str, str, str, str, str]]:
    out = []
    for name in SOURCES:
        out += importlib.import_module(name).summary_rows(_load)
    return out + spec_rows(_load)


def table() -> str:
    lines = ["| benchmark | measure | target | measured | met |", "| --- | --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in rows()]
    dates = sorted({d for p in RESULTS.glob("*.json") if (d := json.loads(p.read_text()).get("date"))})
    return "\n".join(lines) + f"\n\nResults dated {', '.join(dates)}.\n"


def main() -> None:
    readme = HERE / "README.md"
    text = readme.read_text()
    block = f"<!-- results -->\n{table()}<!-- /results -->"
    if "<!-- results -->" in text:
        text = re.sub(r"<!-- results -->.*<!-- /results -->", lambda _: block, text, flags=re.S)
    else:
        text += "\n" + block + "\n"
    readme.write_text(text)
    print(table())


if __name__ == "__main__":
    main()
