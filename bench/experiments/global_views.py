"""Does sgpg-global's reverse pass buy the same model with fewer images? End to end against sgpg.

    python -m bench.experiments.global_views [--scene mini] [--gsd 0.05] [--depth-views 6,12,20] [--out DIR]

Runs `sgpg run` with the paper's planner and with `sgpg-global` at each `min_depth_views` (the pass's
main protection: how many views that can give it a depth every sample keeps), and the random ablation
to the same image count for comparison: a pass that is worth having beats removing as many views at
random. Writes bench/results/global_SCENE.json (images, registered, precision, recall, F at 0.1 m).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench.common import run_row as _run
from bench.common import write, yes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="mini")
    ap.add_argument("--gsd", type=float, default=0.05)
    ap.add_argument("--depth-views", default="6,12,20")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_global_"))
    base = ["--scene", args.scene, "--gsd", str(args.gsd)]
    rows = [_run(root, "sgpg", [*base, "--planner", "sgpg"])]
    full = rows[0]["n_images"] or 0
    for d in (int(x) for x in args.depth_views.split(",")):
        g = _run(root, f"global_d{d}", [*base, "--planner", "sgpg-global", "--set", f"plan.planner.prune.min_depth_views={d}"])
        rows.append(g)
        if full and g["n_images"] and g["n_images"] < full:
            share = round(1 - g["n_images"] / full, 4)
            rows.append(_run(root, f"random_{share:g}", [*base, "--planner", "sgpg", "--ablate-views", str(share),
                                                         "--ablate-seed", "1"]))
    write(f"global_{args.scene}", {"scene": args.scene, "gsd_m": args.gsd, "rows": rows})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    gl = load("global_mini")
    if gl:
        rows = {r["run"]: r for r in gl["rows"]}
        pairs = [(k, next((r for n, r in rows.items() if n.startswith("random") and r["n_images"] == v["n_images"]), None))
                 for k, v in rows.items() if k.startswith("global")]
        text = "; ".join(f"{rows[k]['n_images']} images {100 * rows[k]['fscore_0.1']:.1f}% vs {100 * r['fscore_0.1']:.1f}%"
                         for k, r in pairs if r)
        out.append(("global", "mini: sgpg-global vs random ablation to the same image count, F", "beats random", text,
                    yes(all(rows[k]["fscore_0.1"] > r["fscore_0.1"] for k, r in pairs if r))))
    return out


if __name__ == "__main__":
    main()
