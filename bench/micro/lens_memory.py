"""Peak memory of the lens's per-pixel map at real resolutions (sim.lens.distortion_maps, computed once per
camera before the first photograph), each camera in a fresh child process so that its peak is its own.

    python -m bench.micro.lens_memory

Writes bench/results/lens_memory.json. Before OpenCV was called in chunks (sim.lens.CHUNK), the P4RTK's map took
10.2 GB: projectPoints returns a 15-column Jacobian for every pixel; with chunked calls but the frame's float64 rays
held whole, 1.4 GB (3.4 GB for the 8192 x 5460 P1); in blocks of rows, what this script measures now.
"""

from __future__ import annotations

import json
import subprocess
import sys

from bench.common import write

CAMERAS = ("p4rtk_sim", "p4rtk", "m300_p1_35")
CHILD = ("import json, resource, sys, time\n"
         "from sgpg.geometry.camera import get_camera\n"
         "from sim.lens import distortion_maps, get_lens\n"
         "cam = get_camera(sys.argv[1]); t = time.perf_counter()\n"
         "mx, my, canvas = distortion_maps(cam, get_lens('p4rtk_2018'))\n"
         "print(json.dumps({'camera': sys.argv[1], 'width': cam.width, 'height': cam.height, 'seconds': "
         "time.perf_counter() - t, 'canvas': [canvas.width, canvas.height], "
         "'peak_gb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}))")


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("lens_memory")
    if not r:
        return []
    cells = ", ".join(f"{x['camera']} ({x['width']} x {x['height']}) {x['peak_gb']:.2f} GB in {x['seconds']:.1f} s"
                      for x in r["rows"])
    return [("lens_memory", "peak memory of the P4RTK lens's per-pixel map (once per camera)", "<= 2 GB at 8192 px",
             cells, "yes" if max(x["peak_gb"] for x in r["rows"]) <= 2.0 else "**no**")]


def main() -> None:
    rows = []
    for name in CAMERAS:
        out = subprocess.run([sys.executable, "-c", CHILD, name], capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        print(rows[-1], flush=True)
    write("lens_memory", {"rows": rows})


if __name__ == "__main__":
    main()
