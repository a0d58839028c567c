"""F against a camera-antenna lever arm that is not corrected (issue 29, item 5): bench/experiments/specs/
lever_arm.toml flies the demo's configuration with the reported positions the camera's (corrected), the
antenna's 20 cm above the camera, and 10 cm behind and 20 cm above it, and scores each model.

    python -m bench.experiments.lever_arm [--out DIR] [--workers 2]

Writes bench/results/lever_arm.json.
"""

from __future__ import annotations

from bench.common import spec_main, sweep_scores, write


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("lever_arm")
    if not r:
        return []
    cells = ", ".join(f"{row['lever_arm_m']}: F {100 * row['fscore_0.1']:.1f}%" for row in r["rows"])
    return [("lever_arm", "mini 5 cm, F at 0.1 m against an uncorrected lever arm (forward, left, up; m)", "-", cells,
             "-")]


def main() -> None:
    _, runs = spec_main(__doc__, "lever_arm")
    rows = []
    for name, _, r in runs:
        arm = r.get("flight.realism.lever_arm_m") or [0, 0, 0]
        rows.append(sweep_scores(name, r, lever_arm_m=",".join(f"{float(v):g}" for v in arm)))
    write("lever_arm", {"spec": "bench/experiments/specs/lever_arm.toml"} | {"rows": rows})


if __name__ == "__main__":
    main()
