"""Can the harness tell a worse plan from a good one? Views removed at random, scored end to end.

    python -m bench.experiments.sensitivity [--scene mini] [--gsd 0.05] [--planner sgpg] [--fractions 0,0.1,0.25,0.5]
        [--seeds 1,2,3] [--baseline baselines/mini_quality.json] [--out DIR]

For every fraction and seed, `sgpg run --ablate-views F --ablate-seed S` (the scene, wind and noise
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

from bench.common import ROOT, write, yes
from eval.cli import main as sgpg


def _shown(path: Path) -> str:
    """The baseline as the repository names it (relative), or as given when it lies elsewhere."""
    root = ROOT
    try:
        return str(path.resolve().relative_to(root))
    except ValueError:
        return str(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="mini")
    ap.add_argument("--gsd", type=float, default=0.05)
    ap.add_argument("--planner", default="sgpg", help="the planner whose plan is ablated (default sgpg)")
    ap.add_argument("--fractions", default="0,0.1,0.25,0.5")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--baseline", type=Path, default=ROOT / "baselines" / "mini_quality.json")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_sensitivity_"))
    rows = []
    for f in (float(x) for x in args.fractions.split(",")):
        for seed in (int(s) for s in args.seeds.split(",")):
            run = root / f"ablate{f:g}_seed{seed}"
            extra = ["--ablate-views", str(f), "--ablate-seed", str(seed)] if f > 0 else ["--flight-seed", str(seed)]
            rc = sgpg(["-q", "run", "--scene", args.scene, "--gsd", str(args.gsd), "--planner", args.planner,
                       "--out", str(run), *extra])
            m = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").is_file() else {}
            gate = sgpg(["-q", "regress", "--baseline", str(args.baseline), "--run", str(run)]) if rc == 0 else None
            rows.append({"fraction": f, "seed": seed, "rc": rc, "n_images": m.get("n_images"),
                         "fscore_0.1": (m.get("fscore") or {}).get("0.1"),
                         "precision_0.1": (m.get("precision") or {}).get("0.1"),
                         "recall_0.1": (m.get("recall") or {}).get("0.1"), "gate": {0: "pass", 1: "fail"}.get(gate, gate)})
            print(json.dumps(rows[-1]), flush=True)
    summary = {}
    for f in sorted({r["fraction"] for r in rows}):
        fs = [r["fscore_0.1"] for r in rows if r["fraction"] == f and r["fscore_0.1"] is not None]
        summary[str(f)] = {"fscore_mean": statistics.mean(fs) if fs else None,
                           "fscore_spread": (max(fs) - min(fs)) if fs else None,
                           "gate": [r["gate"] for r in rows if r["fraction"] == f]}
    write(f"sensitivity_{args.scene}", {"scene": args.scene, "gsd_m": args.gsd, "planner": args.planner,
                                        "baseline": _shown(args.baseline),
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
