"""sgpg against sgpg-share, replicated: bench/experiments/specs/planners_replicated.toml (mini at 5 cm, scene and
flight seeds 1-5, which sgpg-share's defaults were not tuned on) run by the sweep machinery, summarised by
eval.experiments.replicates (means, 95% intervals, paired differences).

    python -m bench.experiments.planners_replicated [--out DIR] [--workers 2]

Writes bench/results/planners_replicated.json.
"""

from __future__ import annotations

from bench.common import spec_main, write


def main() -> None:
    from eval.experiments.replicates import summarise

    _, runs = spec_main(__doc__, "planners_replicated")
    rows = [r for _, _, r in runs]
    write("planners_replicated", {"spec": "bench/experiments/specs/planners_replicated.toml"} | summarise(rows))


if __name__ == "__main__":
    main()
