"""Can the harness tell a worse plan from a good one? Views removed at random, scored end to end.

    python -m bench.experiments.sensitivity [--baseline baselines/mini_quality.json] [--out DIR] [--workers 2]

The experiment is two specs run by the sweep machinery: bench/experiments/specs/sensitivity_ablated.toml (the
fractions and seeds) and sensitivity_again.toml (the plan flown again). For every fraction and seed, `sgpg run --ablate-views F --ablate-seed S` (the scene, wind and noise
as they are) and the regression gate against a quality-only baseline (precision, recall and F-score
at 0.1 m: the image count and the planner's own fraction change with an ablation by construction).
Fraction 0 is run once per seed too: the same plan flown again, which the gate must pass. The plan is
the paper's planner's (`sgpg`) by default, the one baselines/mini_quality.json was made from. Reports F
per fraction (mean and spread over the seeds) and the gate's verdicts. Writes
bench/results/sensitivity_SCENE.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

from bench.common import ROOT, run_spec, write, yes
from eval.cli import main as sgpg
from sgpg.contract.status import Outcome


def _shown(path: Path) -> str:
    """The baseline as the repository names it (relative), or as given when it lies elsewhere."""
    root = ROOT
    try:
        return str(path.resolve().relative_to(root))
    except ValueError:
        return str(path)


def _row(folder: Path, row: dict, baseline: Path, fraction: float, seed: int) -> dict:
    m = json.loads((folder / "metrics.json").read_text()) if (folder / "metrics.json").is_file() else {}
    ok = Outcome.of(row["status"]).ok
    gate = sgpg(["-q", "regress", "--baseline", str(baseline), "--run", str(folder)]) if ok else None
    return {"fraction": fraction, "seed": seed, "rc": 0 if ok else 1, "n_images": m.get("n_images"),
            "fscore_0.1": (m.get("fscore") or {}).get("0.1"), "precision_0.1": (m.get("precision") or {}).get("0.1"),
            "recall_0.1": (m.get("recall") or {}).get("0.1"), "gate": {0: "pass", 1: "fail"}.get(gate, gate)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, default=ROOT / "baselines" / "mini_quality.json")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_sensitivity_"))
    rows = []
    for _, folder, row in run_spec("sensitivity_again", root / "again", args.workers):
        rows.append(_row(folder, row, args.baseline, 0.0, int(row["flight.seed"])))
        print(json.dumps(rows[-1]), flush=True)
    for _, folder, row in run_spec("sensitivity_ablated", root / "ablated", args.workers):
        rows.append(_row(folder, row, args.baseline, float(row["plan.planner.ablate_views"]),
                         int(row["plan.planner.ablate_seed"])))
        print(json.dumps(rows[-1]), flush=True)
    summary = {}
    for f in sorted({r["fraction"] for r in rows}):
        fs = [r["fscore_0.1"] for r in rows if r["fraction"] == f and r["fscore_0.1"] is not None]
        summary[str(f)] = {"fscore_mean": statistics.mean(fs) if fs else None,
                           "fscore_spread": (max(fs) - min(fs)) if fs else None,
                           "gate": [r["gate"] for r in rows if r["fraction"] == f]}
    write("sensitivity_mini", {"scene": "mini", "gsd_m": 0.05, "planner": "sgpg", "baseline": _shown(args.baseline),
                               "specs": ["bench/experiments/specs/sensitivity_again.toml",
                                         "bench/experiments/specs/sensitivity_ablated.toml"],
                               "rows": rows, "by_fraction": summary})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    se = load("sensitivity_mini")
    if se:
        by = se["by_fraction"]
        out.append(("sensitivity", "mini: F at 0 / 10 / 25 / 50% of views removed (mean of 3)", "gate passes 0%, fails 25%",
                    " / ".join(f"{100 * by[k]['fscore_mean']:.1f}%" for k in sorted(by, key=float)),
                    yes(set(by["0.0"]["gate"]) == {"pass"} and set(by["0.25"]["gate"]) == {"fail"})))
    return out


if __name__ == "__main__":
    main()
