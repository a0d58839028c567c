"""SGP-G planning end to end, and the plan.json contract. The stages live in their own modules;
this module wires them: geometry -> V1 (polygons, lines) -> V2 (submodular, points) -> route ->
metrics -> plan.json + mission files. Baseline planners (sgpg.baselines) share route and metrics.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh

from sgpg.camera import Camera, get_camera
from sgpg.constants import PLANNERS, SGPG_PLANNERS
from sgpg.energy import M300, UAVParams, path_cost
from sgpg.errors import InputError, PlanningError
from sgpg.files import atomic_dir, dumps, read_json
from sgpg.geometry_stage import Geometry, GeometryConfig, load_scene_proxy, run_geometry
from sgpg.heuristic import HeuristicConfig, ViewTable, h_values, reconstructable_fraction, visibility
from sgpg.orientation import world_from_cam
from sgpg.overlap import line_reconstructable_range
from sgpg.raycast import Raycaster
from sgpg.route import Route, RouteConfig, solve_route
from sgpg.sampling import KIND_NAMES, LINE, POINT, POLYGON, Samples
from sgpg.sdsm import SDSM
from sgpg.submodular import SubmodularConfig, select
from sgpg.viewpoints import ViewpointConfig, Viewpoints, cone_directions, place_viewpoints

log = logging.getLogger(__name__)

PLAN_FORMAT = 1


@dataclass(frozen=True)
class PlanConfig:
    geometry: GeometryConfig
    camera: str = "p4rtk_sim"
    proxy: str = "inter"
    planner: str = "sgpg"
    seed: int = 0
    heuristic: HeuristicConfig = HeuristicConfig()
    submodular: SubmodularConfig = SubmodularConfig()
    route: RouteConfig = RouteConfig()
    compare_solver: str | None = "ortools"   # also solve with this and report its energy
    uav: UAVParams = M300
    uniform_per_m2: float = 1.0              # density of the uniform samples for reconstructable_fraction
    max_uniform: int = 40_000
    alt_ring_deg: float = 20.0               # candidate tilt for unreconstructable polygon/line samples
    timings: bool = True                     # False writes 0 for wall-clock times (byte-identical files)

    def __post_init__(self):
        if self.planner not in PLANNERS:
            raise InputError(f"unknown planner {self.planner!r}; choose one of {', '.join(PLANNERS)}")


@dataclass
class PlanResult:
    plan: dict
    viewpoints: Viewpoints
    route: Route
    home: np.ndarray
    geometry: Geometry | None
    metrics: dict = field(default_factory=dict)
    flight_points: np.ndarray | None = None      # (n, 3) the whole flight: home, legs, viewpoints, home


def cam_rotations(vp: Viewpoints) -> np.ndarray:
    """(n, 3, 3) cam_from_world rotations of the viewpoints."""
    return np.transpose(world_from_cam(vp.yaw, vp.pitch), (0, 2, 1))


@lru_cache(maxsize=32)
def _line_range(camera: Camera, forward: float, side: float) -> tuple[float, float]:
    return line_reconstructable_range(camera, forward, side)


def _extra_line_viewpoints(geo: Geometry, camera: Camera, cfg: PlanConfig, lo: float, hi: float) -> Viewpoints | None:
    """Two more viewpoints per sample of a non-reconstructable line, along its polygons' normals."""
    lines = {l.id: l for l in geo.primitives.lines if not (lo < l.theta_deg < hi)}
    s = geo.samples
    sel = np.flatnonzero((s.kind == LINE) & np.isin(s.primitive, list(lines)))
    if len(sel) == 0:
        return None
    normals = np.concatenate([np.stack([lines[p].normals[0] for p in s.primitive[sel]]),
                              np.stack([lines[p].normals[1] for p in s.primitive[sel]])])
    idx = np.r_[sel, sel]
    pseudo = Samples(s.position[idx], normals, s.area[idx], s.kind[idx], s.primitive[idx], s.u_axis[idx])
    vp = place_viewpoints(pseudo, camera, geo.sdsm, geo.raycaster, cfg.geometry.viewpoints())
    return replace(vp, sample=idx[vp.sample], unplaceable=np.zeros(0, np.int64))


def _alternative_candidates(geo: Geometry, camera: Camera, cfg: PlanConfig, rows: np.ndarray) -> Viewpoints | None:
    """Candidates for unreconstructable polygon/line samples: views tilted alt_ring_deg around n."""
    if len(rows) == 0:
        return None
    s = geo.samples
    vcfg = replace(cfg.geometry.viewpoints(), ring_step_deg=cfg.alt_ring_deg, max_angle_deg=cfg.alt_ring_deg,
                   n_azimuth=4)
    dirs = cone_directions(s.normal[rows], vcfg).reshape(-1, 3)
    idx = np.repeat(rows, 4)
    pseudo = Samples(s.position[idx], dirs, s.area[idx], s.kind[idx], s.primitive[idx], s.u_axis[idx])
    vp = place_viewpoints(pseudo, camera, geo.sdsm, geo.raycaster, replace(vcfg, max_angle_deg=0.0))
    return replace(vp, sample=idx[vp.sample], normal=s.normal[idx[vp.sample]], unplaceable=np.zeros(0, np.int64))


def sample_visible_surface(mesh: trimesh.Trimesh, per_m2: float, max_n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Uniform surface samples (points, normals) of a mesh of visible faces, seeded."""
    n = int(min(max_n, max(100, mesh.area * per_m2)))
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.asarray(pts), mesh.face_normals[face]


def evaluate_views(points: np.ndarray, normals: np.ndarray, vp: Viewpoints, camera: Camera, dmax: float,
                   hcfg: HeuristicConfig, raycaster: Raycaster | None) -> np.ndarray:
    """H of sample points for viewpoints vp (with occlusion when a raycaster is given)."""
    table = visibility(points, normals, vp.position, cam_rotations(vp), camera, dmax, hcfg, raycaster)
    return h_values(table, dmax, hcfg)


def choose_home(sdsm: SDSM, xy: tuple[float, float] | None = None) -> np.ndarray:
    """Take-off hover point: on a free ground cell (nearest the south-west corner unless given), at
    the safety margin plus 1 m; the climb from the ground is vertical."""
    if xy is None:
        free = np.argwhere(sdsm.height <= sdsm.ground_z + 0.05)
        if len(free) == 0:
            raise PlanningError("no free ground cell for take-off; give a take-off point")
        r, c = free[np.lexsort((free[:, 1], free[:, 0]))][0]
        xy = (sdsm.origin[0] + (c + 0.5) * sdsm.cell_m, sdsm.origin[1] + (r + 0.5) * sdsm.cell_m)
    z = float(sdsm.surface(np.array([xy]))[0]) + 1.0
    return np.array([xy[0], xy[1], z])


def sgpg_viewpoints(geo: Geometry, camera: Camera, cfg: PlanConfig, diag: dict) -> Viewpoints:
    """V1 (polygons + lines, with extra line views) and V2 (submodular over point candidates)."""
    vp = geo.viewpoints
    s = geo.samples
    hcfg = cfg.heuristic
    dmax = hcfg.dmax_factor * camera.distance_for_gsd(cfg.geometry.gsd_m)
    lo, hi = _line_range(camera, cfg.geometry.forward, cfg.geometry.side)
    diag["line_theta_range_deg"] = [lo, hi]
    v1 = vp.subset(vp.kind != POINT)
    extra = _extra_line_viewpoints(geo, camera, cfg, lo, hi)
    if extra is not None:
        v1 = Viewpoints.concat([v1, extra])
    diag["extra_line_viewpoints"] = 0 if extra is None else len(extra)
    t1 = visibility(s.position, s.normal, v1.position, cam_rotations(v1), camera, dmax, hcfg, geo.raycaster)
    H1 = h_values(t1, dmax, hcfg)
    un = H1 < hcfg.ht
    diag["samples"] = len(s)
    diag["unrecon_after_v1"] = {KIND_NAMES[k]: int((un & (s.kind == k)).sum()) for k in KIND_NAMES}
    cands = [vp.subset(vp.kind == POINT)]
    alt = _alternative_candidates(geo, camera, cfg, np.flatnonzero(un & (s.kind != POINT)))
    if alt is not None:
        cands.append(alt)
    cand = Viewpoints.concat(cands)
    diag["candidates"] = len(cand)
    if len(cand) == 0:
        diag["submodular"] = {"selected": 0, "stop_reason": "no candidates"}
        return v1
    tc = visibility(s.position, s.normal, cand.position, cam_rotations(cand), camera, dmax, hcfg, geo.raycaster)
    logbook, H = select(H1, s.area, t1, tc, len(cand), dmax, hcfg, cfg.submodular)
    diag["submodular"] = {"selected": len(logbook.selected), "stop_reason": logbook.stop_reason,
                          "eh": logbook.eh, "delta_h": logbook.delta_h, "recon_share": logbook.recon_share}
    diag["samples_reconstructable_v1"] = float((H1 >= hcfg.ht).mean())
    diag["samples_reconstructable_final"] = float((H >= hcfg.ht).mean())
    v2 = cand.subset(np.array(logbook.selected, dtype=np.int64))
    return Viewpoints.concat([v1, v2])


def _route_polyline(home: np.ndarray, vp: Viewpoints, route: Route) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Points of the whole flight (home, legs, viewpoints, back home) with yaw/pitch (deg) and shot flags."""
    from sgpg.export.waypoints import flight_sequence

    views = [{"id": i, "position": vp.position[i], "yaw_deg": float(np.degrees(vp.yaw[i])),
              "pitch_deg": float(np.degrees(vp.pitch[i]))} for i in range(len(vp))]
    seq = flight_sequence(home, views, [o - 1 for o in route.order[1:]], route.legs)
    return seq["points"], seq["yaw_deg"], seq["pitch_deg"], seq["photo"]


def plan(scene_dir: Path, cfg: PlanConfig, progress=None) -> PlanResult:
    """Plan a mission on the scene's proxy (no files written)."""
    t_start = time.perf_counter()
    camera = get_camera(cfg.camera)
    mesh, ground_z = load_scene_proxy(Path(scene_dir), cfg.proxy)
    diag: dict = {}
    seconds: dict = {}
    geo = run_geometry(mesh, camera, cfg.geometry, ground_z, progress=progress)
    seconds.update(geo.seconds)
    diag["geometry"] = geo.counts()
    diag["unplaceable_sample_ids"] = geo.viewpoints.unplaceable.tolist()
    t0 = time.perf_counter()
    if cfg.planner == "sgpg-v1":
        vp = geo.viewpoints.subset(geo.viewpoints.kind != POINT)
    elif cfg.planner == "sgpg":
        vp = sgpg_viewpoints(geo, camera, cfg, diag)
    else:
        from sgpg.baselines import grid_viewpoints

        vp = grid_viewpoints(cfg.planner, geo, camera, cfg.geometry)
    seconds["optimisation_s"] = time.perf_counter() - t0
    if len(vp) == 0:
        raise PlanningError("no viewpoint could be placed: every target is blocked or out of reach")
    if progress:
        progress(6, 8, "route")
    home = choose_home(geo.sdsm)
    nodes = np.vstack([home, vp.position])
    yaw_d = np.r_[0.0, np.degrees(vp.yaw)]
    pitch_d = np.r_[0.0, np.degrees(vp.pitch)]
    rcfg = replace(cfg.route, seed=cfg.seed, max_altitude_m=cfg.geometry.max_altitude_m, ortools_seconds=5.0)
    t0 = time.perf_counter()
    route = solve_route(nodes, yaw_d, pitch_d, geo.sdsm, rcfg, cfg.uav)
    seconds["route_s"] = time.perf_counter() - t0
    clock = (lambda v: v) if cfg.timings else (lambda v: 0.0)
    diag["route"] = {"solver": route.solver, "energy_j": route.cost_j, "seconds": clock(route.seconds)}
    if cfg.compare_solver and cfg.compare_solver != route.solver:
        other = solve_route(nodes, yaw_d, pitch_d, geo.sdsm, rcfg, cfg.uav, solver=cfg.compare_solver)
        diag["route_compare"] = {"solver": other.solver, "energy_j": other.cost_j, "seconds": clock(other.seconds),
                                 "ratio_to_primary": other.cost_j / max(route.cost_j, 1e-9)}
    if progress:
        progress(7, 8, "metrics")
    t0 = time.perf_counter()
    pts, yw, pt, shot = _route_polyline(home, vp, route)
    cost = path_cost(pts, yw, pt, shot, cfg.uav)
    upts, unor = sample_visible_surface(geo.segmentation.mesh, cfg.uniform_per_m2, cfg.max_uniform, cfg.seed)
    d_ref = camera.distance_for_gsd(cfg.geometry.gsd_m)
    if cfg.planner not in SGPG_PLANNERS:
        # a baseline may have had to fly higher than the GSD asks (obstacles): judge it at its own distance
        d_ref = max(d_ref, float(np.median(np.linalg.norm(vp.target - vp.position, axis=1))))
    diag["effective_gsd_m"] = d_ref / camera.fx
    dmax = cfg.heuristic.dmax_factor * d_ref
    Hu = evaluate_views(upts, unor, vp, camera, dmax, cfg.heuristic, geo.raycaster)
    seconds["metrics_s"] = time.perf_counter() - t0
    total = time.perf_counter() - t_start
    metrics = {
        "n_viewpoints": int(len(vp)),
        "path_length_m": cost.length_m,
        "flight_time_s": cost.time_s,
        "energy_j": cost.energy_j,
        "planning_time_s": clock(total),
        "reconstructable_fraction": reconstructable_fraction(Hu, cfg.heuristic),
    }
    diag["uniform_samples"] = int(len(upts))
    diag["h_uniform"] = {"mean": float(Hu.mean()), "median": float(np.median(Hu))}
    diag["stage_seconds"] = {k: clock(v) for k, v in seconds.items()}
    diag["n_by_primitive"] = {KIND_NAMES[k]: int((vp.kind == k).sum()) for k in KIND_NAMES}
    plan_dict = plan_json(scene_dir, cfg, camera, vp, route, home, metrics, diag)
    if progress:
        progress(8, 8, "done")
    return PlanResult(plan_dict, vp, route, home, geo, metrics, pts)


def plan_json(scene_dir, cfg: PlanConfig, camera: Camera, vp: Viewpoints, route: Route, home: np.ndarray,
              metrics: dict, diag: dict) -> dict:
    """The plan.json document (DESIGN.md contract plus `home`, `config` and `diagnostics`)."""
    views = []
    for i in range(len(vp)):
        views.append({"id": i, "position": vp.position[i], "yaw_deg": float(np.degrees(vp.yaw[i])),
                      "pitch_deg": float(np.degrees(vp.pitch[i])), "target": vp.target[i], "normal": vp.normal[i],
                      "primitive": KIND_NAMES[int(vp.kind[i])], "adjusted": bool(vp.adjusted[i])})
    order = [o - 1 for o in route.order[1:]]   # node k is viewpoint k - 1
    return {
        "format": PLAN_FORMAT,
        "scene": "scene",
        "proxy": cfg.proxy,
        "planner": cfg.planner,
        "seed": cfg.seed,
        "camera": {k: v for k, v in camera.to_dict().items()},
        "gsd_m": cfg.geometry.gsd_m,
        "overlap": {"forward": cfg.geometry.forward, "side": cfg.geometry.side},
        "home": home,
        "viewpoints": views,
        "route": order,
        "legs": [l.tolist() for l in route.legs],
        "legs_note": "legs[0]: home -> route[0]; legs[k]: route[k-1] -> route[k]; legs[-1]: route[-1] -> home",
        "metrics": metrics,
        "config": {"heuristic": asdict(cfg.heuristic), "submodular": asdict(cfg.submodular),
                   "route": asdict(cfg.route), "uav": asdict(cfg.uav)},
        "diagnostics": diag,
    }


def _link_scene(scene_dir: Path, run: Path) -> None:
    target = run / "scene"
    if target.exists() or target.is_symlink():
        return
    os.symlink(Path(scene_dir).resolve(), target, target_is_directory=True)


def plan_to_dir(scene_dir: Path, cfg: PlanConfig, out: Path, progress=None, overwrite: bool = False,
                rerun_path: Path | None = None) -> PlanResult:
    """Plan and write RUN/plan.json, RUN/mission/*, RUN/plan.png (and a rerun recording if asked).

    The run folder may already hold other stages (e.g. scene/); only plan outputs are replaced.
    """
    from sgpg.export import export_all
    from sgpg.viz import overview_png

    out = Path(out)
    if (out / "plan.json").exists() and not overwrite:
        raise InputError(f"{out / 'plan.json'} exists (pass --overwrite to replan)")
    meta = read_json(Path(scene_dir) / "scene.json")
    result = plan(scene_dir, cfg, progress)
    out.mkdir(parents=True, exist_ok=True)
    if Path(scene_dir).resolve() != (out / "scene").resolve():
        _link_scene(Path(scene_dir), out)
    with atomic_dir(out / "mission", overwrite=True) as tmp:
        export_all(result, meta, tmp)
    pts = result.flight_points
    overview_png(out / "plan.png", result.geometry, route=pts,
                 title=f"{cfg.planner} plan on {cfg.proxy}: {len(result.viewpoints)} viewpoints")
    if rerun_path:
        from sgpg.viz import save_plan_recording

        save_plan_recording(Path(rerun_path), result.geometry, pts)
    tmp_plan = out / "plan.json.tmp"
    tmp_plan.write_text(dumps(result.plan))
    os.replace(tmp_plan, out / "plan.json")
    return result
