"""Simulator speed (issue 5): physics real-time factor during transit and render fps at 1024x768 on
the built-in scenes (Mesa llvmpipe here). Targets: >= 20x real time, >= 10 frames/s."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import write, yes
from scenes.build import write_scene
from scenes.catalog import get_spec
from sgpg.geometry.camera import get_camera
from sgpg.geometry.orientation import cam_from_world
from sim.camera import render
from sim.control import Controller
from sim.params import VehicleParams
from sim.vehicle import Vehicle
from sim.world import World


def transit_rtf(world: World, seconds: float = 60.0) -> float:
    v = Vehicle(world, VehicleParams(), np.array([0.0, 0.0, 45.0]))
    ctrl = Controller(v.mass, np.array(world.p.getDynamicsInfo(v.body, -1, physicsClientId=world.cid)[2]))
    dt = world.timestep
    t0 = time.perf_counter()
    for k in range(int(seconds / dt)):
        st = v.state()
        ref = np.array([20 * np.sin(k * dt / 10), 20 * np.cos(k * dt / 10), 45.0])
        T, tau = ctrl(*st, ref, np.zeros(3), np.zeros(3), 0.0, dt)
        v.apply(v.rotor_speeds_for(T, tau), np.array([2.0, 1.0, 0.0]), dt, st)
        world.step()
    return seconds / (time.perf_counter() - t0)


def main() -> None:
    cam = get_camera("p4rtk_sim")
    rows = {}
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("mini", "zhlp", "town", "school"):
            scene = Path(tmp) / name
            write_scene(get_spec(name), scene)
            world = World(scene)
            try:
                poses = [cam_from_world(np.r_[rng.uniform(-30, 30, 2), rng.uniform(15, 40)],
                                        rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, -0.3)) for _ in range(40)]
                render(world, cam, poses[0])
                t0 = time.perf_counter()
                for P in poses:
                    render(world, cam, P)
                fps = len(poses) / (time.perf_counter() - t0)
                rtf = transit_rtf(world)
            finally:
                world.close()
            rows[name] = {"render_fps": fps, "physics_rtf": rtf, "resolution": [cam.width, cam.height]}
            print(f"{name:7s} render {fps:5.1f} fps  physics x{rtf:5.1f}", flush=True)
    write("sim", {"scenes": rows, "targets": {"render_fps": 10.0, "physics_rtf": 20.0},
                  "met": {"render_fps": all(r["render_fps"] >= 10 for r in rows.values()),
                          "physics_rtf": all(r["physics_rtf"] >= 20 for r in rows.values())}})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    sim = load("sim")
    if sim:
        rtf = [v["physics_rtf"] for v in sim["scenes"].values()]
        fps = [v["render_fps"] for v in sim["scenes"].values()]
        out.append(("sim", "physics real-time factor in transit", ">= 20x", f"{min(rtf):.0f}-{max(rtf):.0f}x", yes(sim["met"]["physics_rtf"])))
        out.append(("sim", "render fps at 1024x768 (llvmpipe)", ">= 10", f"{min(fps):.1f}-{max(fps):.1f}", yes(sim["met"]["render_fps"])))
    return out


if __name__ == "__main__":
    main()
