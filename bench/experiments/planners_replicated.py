"""The planners replicated: bench/experiments/specs/planners_replicated.toml (the four planners on mini at 5 cm,
scene and flight seeds 1-5, which sgpg-share's defaults were not tuned on) or another replicated spec
(--spec town_replicated: sgpg-share against the oblique survey on town), run by the sweep machinery and
summarised by eval.experiments.replicates (means, 95% intervals, paired differences).

    python -m bench.experiments.planners_replicated [--spec NAME] [--out DIR] [--workers 2]

Writes bench/results/NAME.json.
"""

from __future__ import annotations

from bench.common import spec_main, write


def main() -> None:
    from eval.experiments.replicates import summarise

    args, runs = spec_main(__doc__, lambda a: a.spec,
                           lambda ap: ap.add_argument("--spec", default="planners_replicated", help="a replicated spec"))
    rows = [r for _, _, r in runs]
    write(args.spec, {"spec": f"bench/experiments/specs/{args.spec}.toml"} | summarise(rows))


if __name__ == "__main__":
    main()
