"""Does sgpg-global's reverse pass buy the same model with fewer images? End to end against sgpg.

    python -m bench.experiments.global_views [--out DIR] [--workers 2]

Runs bench/experiments/specs/global_views.toml by the sweep machinery: `sgpg-global` at each
`min_depth_views` (the pass's main protection: how many views that can give it a depth every sample
keeps); beside it the paper's planner and the random ablation to each of its image counts (runs that
depend on the spec's results, so they are made here), for comparison: a pass that is worth having beats
removing as many views at random. Writes bench/results/global_SCENE.json (images, registered, precision, recall, F at 0.1 m).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench.common import collect_row, run_spec, single, spec_runs, write
from bench.common import run_row as _run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_global_"))
    spec, _ = spec_runs("global_views")
    scene, gsd = spec.axes["scene"], float(spec.axes["gsd"])
    base = ["--scene", scene, "--gsd", str(gsd)]
    rows = [_run(root, "sgpg", [*base, "--planner", "sgpg"])]
    full = rows[0]["n_images"] or 0
    for name, folder, _row in run_spec("global_views", root / "global", args.workers):
        g = collect_row(folder.parent, folder.name, [name]) | {"run": f"global_d{_row['plan.planner.prune.min_depth_views']}"}
        rows.append(g)
        if full and g["n_images"] and g["n_images"] < full:
            share = round(1 - g["n_images"] / full, 4)
            rows.append(_run(root, f"random_{share:g}", [*base, "--planner", "sgpg", "--ablate-views", str(share),
                                                         "--ablate-seed", "1"]))
    write(f"global_{scene}", {"scene": scene, "gsd_m": gsd, "spec": "bench/experiments/specs/global_views.toml",
                              "rows": rows})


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
                    single(all(rows[k]["fscore_0.1"] > r["fscore_0.1"] for k, r in pairs if r))))
    return out


if __name__ == "__main__":
    main()
