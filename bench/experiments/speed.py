"""End to end against an older checkout, one after the other on the same machine.

    python -m bench.experiments.speed [--scene mini] [--gsd 0.05] [--old DIR] [--out DIR]

Runs `sgpg run` (scene to score) with this checkout and, when --old names a checkout of an earlier
commit (e.g. `git worktree add /tmp/old 36aad0c`), with that one too, each in its own process with the
same Python; reports wall time, the stages' seconds where the run folder records them, images,
registered images and F-score at 0.1 m, and the ratios. Writes bench/results/speed_SCENE.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import ROOT, write, yes


def _run(code_dir: Path, module: str, scene: str, gsd: float, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(code_dir))
    # the paper's planner on both sides: the same plan, so that only the code's speed differs
    cmd = [sys.executable, "-m", module, "-q", "run", "--scene", scene, "--gsd", str(gsd), "--planner", "sgpg",
           "--out", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=code_dir, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{code_dir}: sgpg run failed ({proc.returncode}): {proc.stderr[-2000:]}")
    m = json.loads((out / "metrics.json").read_text())
    row = {"code": str(code_dir), "wall_s": wall, "n_images": m.get("n_images"), "n_registered": m.get("n_registered"),
           "fscore_0.1": m["fscore"]["0.1"], "precision_0.1": m["precision"]["0.1"], "recall_0.1": m["recall"]["0.1"]}
    ledger = out / "stages.json"
    if ledger.is_file():
        doc = json.loads(ledger.read_text())
        stages = doc.get("stages", doc)             # 36aad0c's ledger keeps the stages at the top level
        row["stage_s"] = {k: v.get("seconds") for k, v in stages.items() if isinstance(v, dict)}
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="mini")
    ap.add_argument("--gsd", type=float, default=0.05)
    ap.add_argument("--old", type=Path, default=None, help="a checkout of the code to compare with")
    ap.add_argument("--old-module", default="sgpg.cli", help="the old checkout's CLI module (36aad0c: sgpg.cli)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_speed_"))
    rows = {}
    if args.old:
        rows["old"] = _run(args.old.resolve(), args.old_module, args.scene, args.gsd, root / "old")
        print(json.dumps(rows["old"]), flush=True)
    rows["new"] = _run(ROOT, "eval.cli", args.scene, args.gsd, root / "new")
    print(json.dumps(rows["new"]), flush=True)
    out = {"scene": args.scene, "gsd_m": args.gsd, "runs": rows}
    if "old" in rows:
        out["time_ratio_new_to_old"] = rows["new"]["wall_s"] / rows["old"]["wall_s"]
        out["fscore_change_pt"] = 100 * (rows["new"]["fscore_0.1"] - rows["old"]["fscore_0.1"])
    write(f"speed_{args.scene}", out)


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    for name in ("speed_mini", "speed_town"):
        sp = load(name)
        if sp:
            new, old = sp["runs"]["new"], sp["runs"].get("old")
            vs = f" vs {old['wall_s'] / 60:.1f} min for {Path(old['code']).name}" if old else ""
            target, met = ("<= 1/3 of the old code", sp["time_ratio_new_to_old"] <= 1 / 3) if old else ("< 15 min", new["wall_s"] < 900)
            out.append(("speed", f"{sp['scene']} at {sp['gsd_m'] * 100:g} cm end to end ({new['n_images']} images)", target,
                        f"{new['wall_s'] / 60:.1f} min{vs}, F {100 * new['fscore_0.1']:.2f}%, "
                        f"{new['n_registered']}/{new['n_images']} registered", yes(met)))
    return out


if __name__ == "__main__":
    main()
