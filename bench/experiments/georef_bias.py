"""F against a known vertical RTK bias (issue 29, item 5): bench/experiments/specs/georef_bias.toml flies the
demo's configuration with every sortie's reported positions 0, 2, 5 and 10 cm high, the SfM prior declaring its
usual 2/2/3 cm, and scores each model; `--gcp` flies the same with five ground control points
(bench/experiments/specs/georef_gcp.toml: sim.gcp lays and marks them, eval.reconstruction.gcp moves the model onto
them) and adds those rows beside the others. `--lever-arm`: F against a camera-antenna lever arm that is not
corrected (bench/experiments/specs/lever_arm.toml: the reported positions the camera's (corrected), the antenna's
20 cm above the camera, and 10 cm behind and 20 cm above it).

    python -m bench.experiments.georef_bias [--gcp | --lever-arm] [--out DIR] [--workers 2]

Writes bench/results/georef_bias.json (rows: without ground control; rows_gcp: with), or with --lever-arm
bench/results/lever_arm.json.
"""

from __future__ import annotations

import json

from bench.common import RESULTS, spec_main, sweep_scores, write


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("georef_bias")
    if not r:
        return []
    out = []
    for key, what in (("rows", ""), ("rows_gcp", ", five ground control points")):
        if r.get(key):
            cells = ", ".join(f"{100 * row['bias_up_m']:g} cm: F {100 * row['fscore_0.1']:.1f}%" for row in r[key])
            out.append(("georef_bias", f"mini 5 cm, F at 0.1 m against a vertical RTK bias on every sortie{what}", "-",
                        cells, "-"))
    arm = load("lever_arm")
    if arm:
        cells = ", ".join(f"{row['lever_arm_m']}: F {100 * row['fscore_0.1']:.1f}%" for row in arm["rows"])
        out.append(("lever_arm", "mini 5 cm, F at 0.1 m against an uncorrected lever arm (forward, left, up; m)", "-",
                    cells, "-"))
    return out


def _options(ap) -> None:
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--gcp", action="store_true", help="the flights with ground control points")
    which.add_argument("--lever-arm", action="store_true", help="the flights with an uncorrected lever arm instead")


def _lever_arm(runs) -> None:
    rows = []
    for name, _, r in runs:
        arm = r.get("flight.realism.lever_arm_m") or [0, 0, 0]
        rows.append(sweep_scores(name, r, lever_arm_m=",".join(f"{float(v):g}" for v in arm)))
    write("lever_arm", {"spec": "bench/experiments/specs/lever_arm.toml"} | {"rows": rows})


def main() -> None:
    args, runs = spec_main(__doc__, lambda a: "lever_arm" if a.lever_arm else "georef_gcp" if a.gcp else "georef_bias",
                           _options)
    if args.lever_arm:
        return _lever_arm(runs)
    spec = "georef_gcp" if args.gcp else "georef_bias"
    rows = []
    for name, _, r in runs:
        bias = r.get("flight.realism.rtk_bias_m") or [0, 0, 0]
        rows.append(sweep_scores(name, r, bias_up_m=float(bias[2])))
        print(rows[-1], flush=True)
    old = json.loads((RESULTS / "georef_bias.json").read_text()) if (RESULTS / "georef_bias.json").is_file() else {}
    key = "rows_gcp" if args.gcp else "rows"
    doc = {k: old[k] for k in ("spec", "rows", "spec_gcp", "rows_gcp") if k in old}
    write("georef_bias", doc | {("spec_gcp" if args.gcp else "spec"): f"bench/experiments/specs/{spec}.toml", key: rows})


if __name__ == "__main__":
    main()
