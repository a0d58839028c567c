"""How much of what the planned views see is the world's edge: the share of each view's below-horizon rays
that hit no geometry, in the world as it was (the scene alone) and with the flight's surroundings
(sim.surroundings), for sgpg, sgpg-share and the two grids on town at 5 cm.

    python -m bench.micro.void_rays [--scene town] [--gsd 0.05]

Rays: a 32 x 24 grid over every planned image (the plan's camera, each view's heading and pitch); a ray
below the horizon (pointing down) that meets nothing is void. Planning only (no flight). Writes
bench/results/void_rays.json. Target (issue 29): at most 2% void with the surroundings.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from bench.common import write, yes

PLANNERS = ("sgpg", "sgpg-share", "oblique", "nadir")
TARGET = 0.02


def view_rays(record, nx: int = 32, ny: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """(origins, unit directions) of a grid of rays over every view of a plan record."""
    from sgpg.geometry.camera import Camera
    from sgpg.geometry.orientation import world_from_cam

    cam = Camera.from_dict(record.camera)
    u, v = np.meshgrid((np.arange(nx) + 0.5) * cam.width / nx, (np.arange(ny) + 0.5) * cam.height / ny)
    d_cam = np.stack([(u.ravel() - cam.cx) / cam.fx, (v.ravel() - cam.cy) / cam.fy, np.ones(u.size)], axis=1)
    d_cam /= np.linalg.norm(d_cam, axis=1, keepdims=True)
    pos = np.array([vp.position for vp in record.viewpoints], float)
    R = world_from_cam(np.radians([vp.yaw_deg for vp in record.viewpoints]),
                       np.radians([vp.pitch_deg for vp in record.viewpoints]))
    dirs = np.einsum("nij,kj->nki", R, d_cam).reshape(-1, 3)
    return np.repeat(pos, len(d_cam), axis=0), dirs


def void_share(record, meshes) -> float:
    """Share of the below-horizon rays of a plan's views that hit none of the meshes."""
    import trimesh

    from sgpg.geometry.raycast import Raycaster

    o, d = view_rays(record)
    down = d[:, 2] < 0
    t, _ = Raycaster(trimesh.util.concatenate(meshes)).cast(o[down], d[down])
    return float((~np.isfinite(t)).mean())


def measure(scene_dir: Path, gsd: float) -> dict:
    from eval.scoring.metrics import evaluated_gt_mesh
    from sgpg.contract.records import SceneRecord
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig
    from sim.flight import flight_extent
    from sim.surroundings import SurroundingsConfig, surroundings_mesh, write_surroundings

    scene = SceneRecord.from_folder(scene_dir)
    gt = evaluated_gt_mesh(scene_dir, scene)
    b = scene.raw["bounds"]
    site = np.array([b["min"][:2], b["max"][:2]], float)
    out = {}
    for name in PLANNERS:
        rec = plan(scene_dir, PlanConfig(GeometryConfig(gsd), planner=name)).record
        with tempfile.TemporaryDirectory() as tmp:
            sur = surroundings_mesh(write_surroundings(Path(tmp), SurroundingsConfig(), site, flight_extent(rec),
                                                       scene.ground_z, built_in=True))
        out[name] = {"views": len(rec.viewpoints), "void_scene_only": void_share(rec, [gt]),
                     "void_with_surroundings": void_share(rec, [gt, sur])}
        print(name, out[name], flush=True)
    return out


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("void_rays")
    if not r:
        return []
    p = r["planners"]
    worst = max(v["void_with_surroundings"] for v in p.values())
    return [("void_rays", f"{r['scene']} {100 * r['gsd_m']:g} cm: below-horizon rays of the planned views that see "
             f"nothing ({', '.join(p)})", f"<= {100 * TARGET:g}% with the surroundings",
             ", ".join(f"{k} {100 * v['void_scene_only']:.1f}% -> {100 * v['void_with_surroundings']:.2f}%"
                       for k, v in p.items()), yes(worst <= TARGET))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="town")
    ap.add_argument("--gsd", type=float, default=0.05)
    args = ap.parse_args()
    from scenes.build import write_scene
    from scenes.catalog import get_spec

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / args.scene
        write_scene(get_spec(args.scene, 0), folder)
        planners = measure(folder, args.gsd)
    write("void_rays", {"scene": args.scene, "gsd_m": args.gsd, "target": TARGET, "planners": planners})


if __name__ == "__main__":
    main()
