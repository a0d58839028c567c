"""F against a known vertical RTK bias (issue 29, item 5): bench/experiments/specs/georef_bias.toml flies the
demo's configuration with every sortie's reported positions 0, 2, 5 and 10 cm high, the SfM prior declaring its
usual 2/2/3 cm, and scores each model.

    python -m bench.experiments.georef_bias [--out DIR] [--workers 2]

Writes bench/results/georef_bias.json.
"""

from __future__ import annotations

from bench.common import spec_main, sweep_scores, write


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("georef_bias")
    if not r:
        return []
    cells = ", ".join(f"{100 * row['bias_up_m']:g} cm: F {100 * row['fscore_0.1']:.1f}%" for row in r["rows"])
    return [("georef_bias", "mini 5 cm, F at 0.1 m against a vertical RTK bias on every sortie", "-", cells, "-")]


def main() -> None:
    _, runs = spec_main(__doc__, "georef_bias")
    rows = []
    for name, _, r in runs:
        bias = r.get("flight.realism.rtk_bias_m") or [0, 0, 0]
        rows.append(sweep_scores(name, r, bias_up_m=float(bias[2])))
        print(rows[-1], flush=True)
    write("georef_bias", {"spec": "bench/experiments/specs/georef_bias.toml", "rows": rows})


if __name__ == "__main__":
    main()
