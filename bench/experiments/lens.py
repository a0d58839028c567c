"""The real lens (issue 30, item 1 in part): bench/experiments/specs/lens.toml photographs the demo's
configuration through the plan's exact pinhole and through one Phantom 4 RTK unit's published lens (sim.lens:
distortion, focal length and principal point SfM is not told), reconstructs each with the plan's camera held
fixed and self-calibrated (OPENCV, from the nominal camera), over scene and flight seeds 1-5, and gives the
means, the paired differences (eval.experiments.replicates) and the calibration errors.

    python -m bench.experiments.lens [--out DIR] [--workers 2]

Writes bench/results/lens.json.
"""

from __future__ import annotations

import json

import numpy as np

from bench.common import spec_main, write


def _calibration(run) -> dict | None:
    m = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").is_file() else {}
    return m.get("calibration")


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("lens")
    if not r:
        return []
    out = []
    for name, c in r["configs"].items():
        f = c["fscore_0.1"]
        cal = r["calibration"].get(name) or {}
        rms = cal.get("reprojection_rms_px")
        cell = "-" if f["mean"] is None else f"{100 * f['mean']:.2f}% [{100 * f['ci'][0]:.2f}, {100 * f['ci'][1]:.2f}]"
        out.append(("lens", f"mini 5 cm, F at 0.1 m, {_short(name)} ({f['n']} of {c['replicates']} replicates)", "-",
                    cell + ("" if rms is None else f"; calibration RMS {rms['mean']:.2f} px, max {cal['reprojection_max_px']['max']:.1f} px"),
                    "-"))
    base = next(iter(r["configs"]), None)
    for p in r["pairs"]:
        f = p["fscore_0.1"]
        if p["a"] != base or f["mean"] is None:
            continue
        out.append(("lens", f"{_short(p['b'])} less {_short(p['a'])}, F at 0.1 m, paired over {f['n']} seeds",
                    "does the interval exclude 0?", f"{100 * f['mean']:+.2f} pt [{100 * f['ci'][0]:+.2f}, "
                    f"{100 * f['ci'][1]:+.2f}], p {f['p']:.3f}", "yes" if f["excludes_zero"] else "no (inside the noise)"))
    return out


def _short(config: str) -> str:
    """'mini_gsd0.05_lensp4rtk-2018_camera_modelOPENCV' -> 'lens p4rtk-2018, SfM camera OPENCV'."""
    import re

    m = re.search(r"lens(.+)_camera_model(.+)$", config)
    return f"lens {m.group(1)}, SfM camera {m.group(2)}" if m else config


def main() -> None:
    from eval.experiments.replicates import groups, summarise

    _, runs = spec_main(__doc__, "lens")
    rows = [r for _, _, r in runs]
    s = summarise(rows)
    cal: dict = {}
    folder = {r["name"]: run for _, run, r in runs}
    for config, reps in groups(rows).items():
        errs = [c for r in reps.values() if (c := _calibration(folder[r["name"]])) and "reprojection_rms_px" in c]
        if errs:
            cal[config] = {k: {"mean": float(np.mean([e[k] for e in errs])), "max": float(np.max([e[k] for e in errs])),
                               "n": len(errs)}
                           for k in ("focal_error_pct", "principal_point_error_px", "reprojection_rms_px",
                                     "reprojection_max_px")}
    write("lens", {"spec": "bench/experiments/specs/lens.toml"} | s | {"calibration": cal})


if __name__ == "__main__":
    main()
