"""F against a known vertical RTK bias (issue 29, item 5): bench/experiments/specs/georef_bias.toml flies the
demo's configuration with every sortie's reported positions 0, 2, 5 and 10 cm high, the SfM prior declaring its
usual 2/2/3 cm, and scores each model; `--gcp` flies the same with five ground control points
(bench/experiments/specs/georef_gcp.toml: sim.gcp lays and marks them, eval.reconstruction.gcp moves the model onto
them) and adds those rows beside the others.

    python -m bench.experiments.georef_bias [--gcp] [--out DIR] [--workers 2]

Writes bench/results/georef_bias.json (rows: without ground control; rows_gcp: with).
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
    return out


def main() -> None:
    args, runs = spec_main(__doc__, lambda a: "georef_gcp" if a.gcp else "georef_bias",
                           lambda ap: ap.add_argument("--gcp", action="store_true",
                                                      help="the flights with ground control points"))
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
