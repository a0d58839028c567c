"""F against a known vertical RTK bias (issue 29, item 5): bench/experiments/specs/georef_bias.toml flies the
demo's configuration with every sortie's reported positions 0, 2, 5 and 10 cm high, the SfM prior declaring its
usual 2/2/3 cm, and scores each model.

    python -m bench.experiments.georef_bias [--out DIR] [--workers 2]

Writes bench/results/georef_bias.json.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench.common import run_spec, write


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("georef_bias")
    if not r:
        return []
    cells = ", ".join(f"{100 * row['bias_up_m']:g} cm: F {100 * row['fscore_0.1']:.1f}%" for row in r["rows"])
    return [("georef_bias", "mini 5 cm, F at 0.1 m against a vertical RTK bias on every sortie", "-", cells, "-")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (resumable; default: a temporary folder)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_georef_bias_"))
    rows = []
    for name, _, r in run_spec("georef_bias", root, args.workers):
        bias = r.get("flight.realism.rtk_bias_m") or [0, 0, 0]
        rows.append({"run": name, "bias_up_m": float(bias[2]), "status": r["status"], "n_registered": r["n_registered"],
                     "n_images": r["n_images"], "fscore_0.1": r["fscore_0.1"], "precision_0.1": r["precision_0.1"],
                     "recall_0.1": r["recall_0.1"], "fscore_buildings_0.1": r.get("fscore_buildings_0.1")})
        print(rows[-1], flush=True)
    write("georef_bias", {"spec": "bench/experiments/specs/georef_bias.toml", "rows": rows})


if __name__ == "__main__":
    main()
