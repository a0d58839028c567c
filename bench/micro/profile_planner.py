"""Profile full SGP-G planning of `town` (inter proxy, p4rtk_sim, GSD 2 cm) with pyinstrument
(issue 8.6). Writes bench/results/profile_<label>.txt (the call tree) and merges the stage times,
wall and CPU, into bench/results/profile.json under <label>, so that a before/after pair of one
optimisation sits side by side:

    python -m bench.micro.profile_planner --label before      # on the old code
    python -m bench.micro.profile_planner --label after       # on the new code

Not run by `make bench` (its name does not start with bench_); planner.py and
route.py measure the same stages without the profiler's overhead.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from bench.common import RESULTS, machine
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.plan.planner import PlanConfig, plan
from sgpg.primitives.candidates import GeometryConfig


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--label", required=True)
    ap.add_argument("--scene", default="town")
    a = ap.parse_args()
    from pyinstrument import Profiler

    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / a.scene
        write_scene(get_spec(a.scene), scene)
        cfg = PlanConfig(GeometryConfig(0.02), proxy="inter", planner="sgpg")
        plan(scene, cfg)                       # warm-up: imports, open3d start-up
        prof = Profiler(interval=0.002)
        c0, t0 = time.process_time(), time.perf_counter()
        prof.start()
        r = plan(scene, cfg)
        prof.stop()
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"profile_{a.label}.txt").write_text(prof.output_text(unicode=False, color=False))
    path = RESULTS / "profile.json"
    data = json.loads(path.read_text()) if path.exists() else {"benchmark": "profile", "runs": {}}
    data["machine"] = machine()
    data["runs"][a.label] = {"date": time.strftime("%Y-%m-%d %H:%M"), "scene": a.scene,
                             "wall_s": wall, "cpu_s": cpu, "stage_s": r.timings["stage_seconds"],
                             "viewpoints": r.metrics["n_viewpoints"], "energy_j": r.metrics["energy_j"],
                             "path_length_m": r.metrics["path_length_m"]}
    path.write_text(json.dumps(data, indent=1))
    print(json.dumps(data["runs"][a.label], indent=1))


if __name__ == "__main__":
    main()
