"""What one photograph costs the simulator at the real camera (issue 30, item 4), step by step: the EGL
render of the lens's pinhole canvas, the lens warp, the image effects (exposure, light, vignetting, sensor
noise) and the PNG written and read back, for the Phantom 4 RTK at 4864 x 3648 through its published lens and
for the 1024-px simulation camera (zhlp, ten oblique views at about 73 m, medians); then a whole flight at the
real camera: zhlp's 45-45 plan at 2 cm (sgpg-v1, default surfaces) thinned to a tenth of its views (13),
flown through the lens, seconds per photograph.

    python -m bench.micro.frame_cost --label after
    (cd OLD_CHECKOUT && python /path/to/bench/micro/frame_cost.py --label before --results /path/to/bench/results)

Each label's rows are kept in bench/results/frame_cost.json, so the code before a change can be measured by
this same script run from its checkout.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from bench import common
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.geometry.camera import get_camera
from sgpg.geometry.orientation import cam_from_world
from sim.camera import degrade, render
from sim.lens import apply, distortion_maps, get_lens
from sim.params import Realism
from sim.recorder import write_image
from sim.world import World

N_VIEWS = 10


def _time(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def _frames(world: World, camera: str, lens: str | None, folder: Path) -> dict:
    cam = get_camera(camera)
    maps = distortion_maps(cam, get_lens(lens)) if lens else None
    canvas = cam if maps is None else maps[2]
    rng = np.random.default_rng(0)
    steps: dict[str, list[float]] = {"render": [], "lens": [], "effects": [], "png_write_read": []}
    for k in range(N_VIEWS):
        a = 2 * np.pi * k / N_VIEWS
        pose = cam_from_world(np.array([60 * np.cos(a), 60 * np.sin(a), 55.0]), a + np.pi, -0.6)
        rgb, dt = _time(render, world, canvas, pose)
        steps["render"].append(dt)
        if maps is not None:
            rgb, dt = _time(apply, rgb, maps)
            steps["lens"].append(dt)
        rgb, dt = _time(degrade, rgb, Realism(), rng)
        steps["effects"].append(dt)
        _, dt = _time(write_image, folder / f"{camera}_{k}.png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        steps["png_write_read"].append(dt)
    med = {k: statistics.median(v) for k, v in steps.items() if v}
    return {"camera": camera, "lens": lens, "size": [cam.width, cam.height], "canvas": [canvas.width, canvas.height],
            "median_s": med, "total_s": sum(med.values())}


FLIGHT = ["--scene", "zhlp", "--planner", "sgpg-v1", "--gsd", "0.02", "--overlap", "45-45", "--camera", "p4rtk",
          "--lens", "p4rtk_2018", "--surfaces", "default", "--ablate-views", "0.9"]


def _flight(tmp: Path) -> dict:
    """The thinned real-camera flight, through the CLI of the checkout this runs in; the fly stage's seconds."""
    run = tmp / "run"
    cli = [sys.executable, "-m", "eval.cli", "-q", "run", "--out", str(run), *FLIGHT]
    subprocess.run([*cli, "--until", "plan"], check=True, capture_output=True)
    t0 = time.perf_counter()
    subprocess.run([*cli, "--until", "fly"], check=True, capture_output=True)
    wall = time.perf_counter() - t0
    n = len(json.loads((run / "flight" / "captures.json").read_text()))
    return {"args": FLIGHT, "photographs": n, "fly_s": wall, "per_photograph_s": wall / n}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", default="after", help="the name of this code's rows (e.g. before, after)")
    ap.add_argument("--results", type=Path, default=common.RESULTS, help="folder of frame_cost.json")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "zhlp"
        write_scene(get_spec("zhlp"), scene)
        world = World(scene)
        try:
            for camera, lens in (("p4rtk_sim", None), ("p4rtk", "p4rtk_2018")):
                rows.append(_frames(world, camera, lens, Path(tmp)))
                print(rows[-1], flush=True)
        finally:
            world.close()
        flight = _flight(Path(tmp))
        print(flight, flush=True)
    path = a.results / "frame_cost.json"
    old = json.loads(path.read_text()) if path.is_file() else {}
    labels = {**old.get("labels", {}), a.label: {"rows": rows, "flight": flight, "date": time.strftime("%Y-%m-%d")}}
    common.RESULTS = a.results
    common.write("frame_cost", {"scene": "zhlp", "views": N_VIEWS, "labels": labels,
                                "machine_note": "2-core VM; see each label's date",
                                **({"note": old["note"]} if "note" in old else {})})   # how the labels were measured


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    d = load("frame_cost")
    if not d:
        return []
    out = []
    for label, v in d["labels"].items():
        out += [("frame_cost", f"{label}: one photograph, {r['camera']} {r['size'][0]} x {r['size'][1]}"
                 + (f" through {r['lens']}" if r["lens"] else ""), "-",
                 f"{r['total_s']:.2f} s: " + ", ".join(f"{k} {x:.2f}" for k, x in r["median_s"].items()), "-")
                for r in v["rows"]]
        f = v["flight"]
        out.append(("frame_cost", f"{label}: zhlp 2 cm flight at the real camera through its lens, "
                    f"{f['photographs']} photographs", "-", f"{f['per_photograph_s']:.1f} s a photograph "
                    f"({f['fly_s']:.0f} s)", "-"))
    return out


if __name__ == "__main__":
    main()
