"""The real camera end to end (issue 30, item 1): mini at 2 cm with the full-resolution Phantom 4 RTK (4864 x 3648)
photographing through its published lens (sim.lens p4rtk_2018), self-calibrated by SfM (OPENCV), reconstructed at
two stated sizes: SIFT on images downscaled to 1,280 px with stereo at full size (the defaults before it), and
SIFT at half size (2,432 px) with stereo at half size (the defaults it led to). One flight, reconstructed twice.
The first row's peak memory includes the flight (rendering through the lens); the second is reconstruction
only.

    python -m bench.experiments.real_camera [--out DIR]

Each reconstruction runs in its own process so that its peak resident memory is its own. Single runs (scene and
flight seed 0): a cost and feasibility measurement, not a comparison within the noise. Writes
bench/results/real_camera.json.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import write

BASE = ["--scene", "mini", "--gsd", "0.02", "--camera", "p4rtk", "--lens", "p4rtk_2018", "--sfm-camera", "OPENCV"]
CONFIGS = {
    "sift1280_dense_full": ["--set", "reconstruct.sfm.max_image_size=1280", "--set", "reconstruct.dense.max_image_px=0"],
    # the defaults this benchmark led to (sfm.max_image_size; dense.max_image_px since halved again, to 1216)
    "sift2432_dense_half": ["--set", "reconstruct.dense.max_image_px=2432"],
}
CHILD = ("import resource, sys, time\n"
         "from eval.cli import main\n"
         "t = time.perf_counter(); rc = main(sys.argv[1:])\n"
         "print('RESULT', rc, time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20)")


def _run(folder: Path, args: list[str]) -> dict:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD, "-q", "run", "--out", str(folder), *BASE, *args],
                         capture_output=True, text=True)
    line = next((x for x in out.stdout.splitlines() if x.startswith("RESULT")), None)
    if line is None:
        raise RuntimeError(f"{folder.name}: no result ({out.stderr.strip().splitlines()[-1:]})")
    _, rc, wall, peak = line.split()
    m = json.loads((folder / "metrics.json").read_text()) if (folder / "metrics.json").is_file() else {}
    recon = json.loads((folder / "recon" / "summary.json").read_text()) if (folder / "recon" / "summary.json").is_file() else {}
    cal = (recon.get("sfm") or {}).get("calibration") or {}
    row = {"run": folder.name, "args": args, "rc": int(rc), "wall_s": float(wall), "peak_gb": float(peak),
           "elapsed_s": time.perf_counter() - t0, "n_images": m.get("n_images"), "n_registered": m.get("n_registered"),
           **{f"{k}_0.1": (m.get(k) or {}).get("0.1") for k in ("precision", "recall", "fscore")},
           "calibration_rms_px": cal.get("reprojection_rms_px"), "calibration_max_px": cal.get("reprojection_max_px"),
           "sfm_s": sum(((recon.get("sfm") or {}).get("seconds") or {}).values()),
           "dense_s": (recon.get("dense") or {}).get("seconds")}
    print(json.dumps(row), flush=True)
    return row


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("real_camera")
    if not r:
        return []
    out = []
    for i, row in enumerate(r["rows"]):
        f = row.get("fscore_0.1")
        scope = "the whole run" if i == 0 else "reconstruction only"
        out.append(("real_camera", f"mini 2 cm, P4RTK 4864 x 3648 through its lens, self-calibrated: {row['run']}", "-",
                    f"{row['n_registered']}/{row['n_images']} registered, F {100 * f:.1f}% (P "
                    f"{100 * row['precision_0.1']:.1f}, R {100 * row['recall_0.1']:.1f}); calibration "
                    f"{row['calibration_rms_px']:.1f} px RMS; SfM {row['sfm_s']:.0f} s, dense {row['dense_s']:.0f} s, "
                    f"peak {row['peak_gb']:.1f} GB ({scope})" if f is not None else f"rc {row['rc']}: no score", "-"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="bench_real_camera_"))
    rows, first = [], None
    for name, extra in CONFIGS.items():
        folder = root / name
        if first is not None and not folder.exists():           # the same flight, reconstructed again
            shutil.copytree(first, folder, ignore=shutil.ignore_patterns("recon", "evaluation", "metrics.json", ".sgpg.lock",
                                                                         "report.*", "run.rrd"))
        rows.append(_run(folder, extra))
        first = first or folder
    write("real_camera", {"base_args": BASE, "rows": rows})


if __name__ == "__main__":
    main()
