"""sgpg against sgpg-share, replicated: bench/experiments/specs/planners_replicated.toml (mini at 5 cm, scene and
flight seeds 1-5, which sgpg-share's defaults were not tuned on) run by the sweep machinery, summarised by
eval.experiments.replicates (means, 95% intervals, paired differences).

    python -m bench.experiments.planners_replicated [--out DIR] [--workers 2]

Writes bench/results/planners_replicated.json.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench.common import run_spec, write


def main() -> None:
    from eval.experiments.replicates import summarise

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (resumable; default: a temporary folder)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_planners_replicated_"))
    rows = [r for _, _, r in run_spec("planners_replicated", root, args.workers)]
    write("planners_replicated", {"spec": "bench/experiments/specs/planners_replicated.toml"} | summarise(rows))


if __name__ == "__main__":
    main()
