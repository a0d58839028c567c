"""Planning end to end, as one function: scene folder + `PlanConfig` -> `PlanResult` (nothing written).

site (proxy, SDSM) -> viewpoints (SGP-G: geometry, V1, V2; or a grid baseline) -> route -> metrics
-> the plan record. Writing plan.json and the mission files is sgpg.plan.output's job.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from sgpg.constants import DEFAULT_MARGIN_M, PROXIES
from sgpg.contract.records import PlanRecord, SceneRecord, SortieRecord, ViewpointRecord
from sgpg.errors import InputError, PlanningError
from sgpg.geometry.camera import Camera, get_camera
from sgpg.geometry.raycast import Raycaster
from sgpg.options import opt
from sgpg.plan.geometry_arrays import PlanPicture
from sgpg.plan.limits import check_plan_request
from sgpg.plan.predictor import predict
from sgpg.planners.context import PlannerContext
from sgpg.planners.facades import ShareConfig
from sgpg.planners.registry import DEFAULT_PLANNER, NAMES, get_planner, planner_help
from sgpg.planners.reverse_pass import PruneConfig
from sgpg.planners.selection import cam_rotations
from sgpg.primitives.candidates import Geometry, GeometryConfig, run_geometry
from sgpg.primitives.sampling import KIND_NAMES, sample_visible_surface
from sgpg.primitives.segment import visible_mesh
from sgpg.primitives.viewpoints import Viewpoints
from sgpg.reconstructability.heuristic import (
    HeuristicConfig,
    h_values,
    reconstructable_fraction,
    visibility,
)
from sgpg.reconstructability.submodular import SubmodularConfig
from sgpg.route.clearance import check_flight
from sgpg.route.energy import UAVParams, path_cost
from sgpg.route.flightpath import FlightPath
from sgpg.route.solver import Route, RouteConfig, solve_route
from sgpg.route.sorties import BatteryConfig, Piece, Tour, cut_sorties, joined_legs
from sgpg.site.area import containment, containment_each, in_targets
from sgpg.site.build import Site, build_site
from sgpg.site.proxy import deficit_cause, load_proxy
from sgpg.site.sdsm import SDSM

log = logging.getLogger(__name__)

USELESS_BELOW = 0.5            # a plan reconstructing less than this share of the surface is flagged


@dataclass(frozen=True)
class PlanConfig:
    geometry: GeometryConfig = opt(factory=GeometryConfig, help="GSD, overlap, SDSM, segmentation, primitives")
    camera: str = opt("p4rtk_sim", "camera preset (p4rtk, p4rtk_field, smith2018, urbanscene, m300_p1_35, each "
                      "also as NAME_sim, about 1000 px wide)", flag="camera")
    proxy: str = opt("inter", "proxy to plan on", flag="proxy", choices=PROXIES)
    planner: str = opt(DEFAULT_PLANNER, planner_help(), flag="planner", choices=NAMES)
    seed: int = opt(0, "seed of the route search (ACO)", flag="route-seed", metavar="N")
    heuristic: HeuristicConfig = opt(factory=HeuristicConfig, help="reconstructability heuristic H")
    submodular: SubmodularConfig = opt(factory=SubmodularConfig, help="submodular selection (Eq. 5)")
    prune: PruneConfig = opt(factory=PruneConfig, help="sgpg-global's reverse pass")
    share: ShareConfig = opt(factory=ShareConfig, help="sgpg-share's facades")
    route: RouteConfig = opt(factory=RouteConfig, help="route solver")
    compare: bool = opt(False, "also solve the route with OR-Tools and report its energy (about 10 s more)",
                        flag="compare", negate="no-compare")
    uav: UAVParams = opt(factory=UAVParams, help="vehicle of the energy model (Eq. 6)")
    battery: BatteryConfig = opt(factory=BatteryConfig, help="battery: sorties are cut to fit it")
    uniform_per_m2: float = opt(1.0, "density of the uniform samples of the reconstructable fraction, per m^2")
    max_uniform: int = opt(40_000, "most uniform samples of the reconstructable fraction")
    alt_ring_deg: float = opt(20.0, "tilt of the extra candidates for unreconstructed polygon/line samples, deg")
    force: bool = opt(False, "accept an overlap above 0.9 and work beyond the size limits", flag="force")
    ablate_views: float = opt(0.0, "remove this share of the chosen views at random before routing (a research "
                              "tool: what does each view buy?)", flag="ablate-views", metavar="FRACTION")
    ablate_seed: int = opt(0, "seed of --ablate-views", flag="ablate-seed", metavar="S")

    def __post_init__(self):
        get_planner(self.planner)
        if self.proxy not in PROXIES:
            raise InputError(f"unknown proxy {self.proxy!r}; choose one of {', '.join(PROXIES)}")
        if not 0.0 <= self.ablate_views < 1.0:
            raise InputError(f"--ablate-views takes a share in [0, 1), got {self.ablate_views}")


@dataclass
class PlanResult:
    record: PlanRecord
    viewpoints: Viewpoints
    route: Route
    home: np.ndarray
    site: Site
    geometry: Geometry | None                  # SGP-G planners only
    flight: FlightPath                         # the whole flight: home, legs, viewpoints, home
    picture: PlanPicture
    metrics: dict = field(default_factory=dict)
    config: PlanConfig | None = None           # the config the plan was made with (margin resolved)
    timings: dict = field(default_factory=dict)  # wall-clock seconds: planning_time_s, stage_seconds (not in plan.json)

    @property
    def plan(self) -> dict:
        """plan.json as a dict."""
        return self.record.to_dict()


def evaluate_views(points: np.ndarray, normals: np.ndarray, vp: Viewpoints, camera: Camera, dmax: float,
                   hcfg: HeuristicConfig, raycaster: Raycaster | None) -> np.ndarray:
    """H of sample points for viewpoints vp (with occlusion when a raycaster is given)."""
    table = visibility(points, normals, vp.position, cam_rotations(vp), camera, dmax, hcfg, raycaster)
    return h_values(table, dmax, hcfg)


def choose_home(sdsm: SDSM, xy: tuple[float, float] | None = None, area=None) -> np.ndarray:
    """Take-off hover point: over a free ground cell (no obstacle within the safety reach), inside the proxy's
    extent and nearest its south-west corner, or for a cut site (`area`, a CutArea) inside the imported area
    by the margin and nearest the targets; unless given. At the safety margin plus 1 m; the climb from the
    ground is vertical."""
    if xy is None:
        ok = sdsm.safe <= sdsm.ground_z + sdsm.margin_m + 0.05
        ny, nx = sdsm.shape
        cx = sdsm.origin[0] + (np.arange(nx) + 0.5) * sdsm.cell_m
        cy = sdsm.origin[1] + (np.arange(ny) + 0.5) * sdsm.cell_m
        if area is None and sdsm.extent is not None:
            ok &= ((cy[:, None] >= sdsm.extent[0, 1]) & (cy[:, None] <= sdsm.extent[1, 1])
                   & (cx[None, :] >= sdsm.extent[0, 0]) & (cx[None, :] <= sdsm.extent[1, 0]))
        free = np.argwhere(ok)
        if area is not None and len(free):
            centres = np.c_[cx[free[:, 1]], cy[free[:, 0]]]
            inside = containment_each(centres, area.imported) >= sdsm.margin_m
            free, centres = free[inside], centres[inside]
            gap = np.linalg.norm(np.maximum(np.maximum(area.targets[0] - centres, centres - area.targets[1]), 0), axis=1)
            free = free[np.lexsort((free[:, 1], free[:, 0], np.round(gap, 3)))]
        if len(free) == 0:
            where = "" if area is None else f" inside the imported area (the --bbox grown by {area.reach_m:g} m)"
            raise PlanningError(f"no free ground cell for take-off{where}; give a take-off point"
                                + ("" if area is None else " or import the site again with a larger --reach"))
        r, c = free[0] if area is not None else free[np.lexsort((free[:, 1], free[:, 0]))][0]
        xy = (sdsm.origin[0] + (c + 0.5) * sdsm.cell_m, sdsm.origin[1] + (r + 0.5) * sdsm.cell_m)
    z = float(sdsm.surface(np.array([xy]))[0]) + 1.0
    return np.array([xy[0], xy[1], z])


def resolve_margin(cfg: PlanConfig, scene: SceneRecord, diag: dict) -> PlanConfig:
    """The config with the margin it will use: as given, or the default raised to cover the proxy's
    recorded deficit (how far the GT rises above it) when that exceeds half the default."""
    asked = cfg.geometry.sdsm.margin_m
    deficit = ((scene.raw.get("proxies") or {}).get(cfg.proxy) or {}).get("deficit") or {}
    worst = float(deficit.get("max_m", 0.0))
    margin = DEFAULT_MARGIN_M if asked is None else float(asked)
    if worst > 0.5 * margin:
        text = (f"the {cfg.proxy} proxy is up to {worst:.2f} m below the GT{deficit_cause(deficit)} "
                f"({100 * deficit.get('share_above_1m', 0):.1f}% of its footprint by more than 1 m)")
        if asked is None:
            margin = DEFAULT_MARGIN_M + worst
            log.warning("%s: safety margin raised from %.1f to %.1f m (give --margin to keep your own)", text,
                        DEFAULT_MARGIN_M, margin)
        else:
            log.warning("%s, more than half the %.1f m margin you gave", text, margin)
    diag["margin"] = {"asked_m": asked, "used_m": margin, "proxy_deficit": deficit or None}
    if asked is None and margin > DEFAULT_MARGIN_M:
        diag["margin"]["raised_for"] = text
    return replace(cfg, geometry=replace(cfg.geometry, sdsm=replace(cfg.geometry.sdsm, margin_m=margin)))


def _viewpoints(site: Site, camera: Camera, cfg: PlanConfig, diag: dict, seconds: dict, progress):
    """The planner's viewpoints (sgpg.planners.registry), and the SGP-G geometry (None for the grid baselines)."""
    planner = get_planner(cfg.planner)
    geo = None
    if planner.primitives:
        scaled = (lambda k, n, label: progress(k, 8, label)) if progress else None
        geo = run_geometry(site.mesh, camera, cfg.geometry, site.ground_z, progress=scaled, site=site)
        seconds.update(geo.seconds)
        diag["geometry"] = geo.counts()
        diag["unplaceable_sample_ids"] = geo.viewpoints.unplaceable.tolist()
    else:
        seconds.update(site.seconds)
    step = (lambda label: progress(5, 8, label)) if progress and planner.primitives else (lambda label: None)
    t0 = time.perf_counter()
    planned = planner.run(PlannerContext(site, camera, geo, step), planner.settings(cfg))
    seconds["optimisation_s"] = time.perf_counter() - t0
    diag.update(planned.diagnostics)
    return planned.viewpoints, geo


def _route(site: Site, vp: Viewpoints, cfg: PlanConfig, diag: dict, seconds: dict) -> tuple[np.ndarray, Route]:
    home = choose_home(site.sdsm, area=site.area)
    nodes = np.vstack([home, vp.position])
    yaw_d, pitch_d = np.r_[0.0, np.degrees(vp.yaw)], np.r_[0.0, np.degrees(vp.pitch)]
    rcfg = effective_route_config(cfg)
    route = solve_route(nodes, yaw_d, pitch_d, site.sdsm, rcfg, cfg.uav)
    diag["route"] = {"solver": route.solver, "energy_j": route.cost_j}
    seconds["route_solver_s"] = route.seconds
    if cfg.compare and route.solver != "ortools":
        other = solve_route(nodes, yaw_d, pitch_d, site.sdsm, rcfg, cfg.uav, solver="ortools")
        seconds["route_compare_s"] = other.seconds
        diag["route_compare"] = {"solver": other.solver, "energy_j": other.cost_j,
                                 "ratio_to_primary": other.cost_j / max(route.cost_j, 1e-9)}
    return home, route


def _safe_route(site: Site, vp: Viewpoints, cfg: PlanConfig, diag: dict, seconds: dict, rounds: int = 3):
    """Route the viewpoints, check the flight's 3D clearance to the proxy, drop the viewpoints that
    break the margin and route again; a plan that still breaks it is refused, never returned."""
    margin = cfg.geometry.sdsm.margin_m
    keep = np.arange(len(vp))
    dropped: list[int] = []
    for _ in range(rounds):
        home, route = _route(site, vp.subset(keep), cfg, diag, seconds)
        pieces = _cut_sorties(site, vp.subset(keep), home, route, cfg)
        flight = _flight_path(home, vp.subset(keep), route)
        c = check_flight(site.raycaster, flight, list(range(len(keep))), margin)
        if c.ok:
            break
        if not c.close_viewpoints:          # legs between good viewpoints: the route itself is at fault
            raise PlanningError(f"the route cannot keep the {margin:g} m margin: {c.summary()}")
        dropped += keep[c.close_viewpoints].tolist()
        log.warning("dropped %d viewpoints closer than the %.1f m margin to the proxy (ids before dropping: %s)",
                    len(c.close_viewpoints), margin, keep[c.close_viewpoints].tolist()[:20])
        keep = np.delete(keep, c.close_viewpoints)
        if len(keep) == 0:
            raise PlanningError("no viewpoint keeps the safety margin to the proxy")
    else:
        raise PlanningError(f"the plan still breaks the {margin:g} m margin after {rounds} rounds: {c.summary()}")
    diag["clearance"] = c.to_dict() | {"dropped_viewpoints": sorted(dropped)}
    return vp.subset(keep), home, route, flight, pieces


def check_inside_imported(flight: FlightPath, area, margin: float) -> float:
    """How far inside the imported area (a --bbox cut grown by its reach) the whole flight stays, take-off
    included; PlanningError naming the point when it comes closer to the edge than the margin."""
    c = containment(flight.points, area.imported)
    if c.ok(margin):
        return c.inside_m
    vid = int(flight.viewpoint_id[c.worst])
    what = ("the take-off point" if c.worst == 0 else f"viewpoint {vid}" if vid >= 0
            else "a leg, transit or return point")
    x, y = flight.points[c.worst, :2]
    side = (f"{-c.inside_m:.1f} m outside it" if c.inside_m < 0
            else f"{c.inside_m:.1f} m from its edge, inside the {margin:g} m margin")
    raise PlanningError(f"the flight leaves the imported area (the --bbox grown by --reach {area.reach_m:g} m, where "
                        f"every obstacle is known): {what} at ({x:.1f}, {y:.1f}) is {side}; import the site again "
                        f"with a larger --reach")


def ablate(vp: Viewpoints, cfg: PlanConfig, diag: dict) -> Viewpoints:
    """The views less a random share `cfg.ablate_views` of them (seeded), for sensitivity studies."""
    if cfg.ablate_views <= 0.0:
        return vp
    rng = np.random.default_rng(cfg.ablate_seed)
    n_drop = int(round(cfg.ablate_views * len(vp)))
    drop = np.sort(rng.choice(len(vp), size=min(n_drop, len(vp) - 1), replace=False))
    diag["ablation"] = {"fraction": cfg.ablate_views, "seed": cfg.ablate_seed, "views_before": int(len(vp)),
                        "removed": int(len(drop))}
    log.warning("ablation: %d of %d views removed at random (seed %d)", len(drop), len(vp), cfg.ablate_seed)
    return vp.subset(np.setdiff1d(np.arange(len(vp)), drop))


def _cut_sorties(site: Site, vp: Viewpoints, home: np.ndarray, route: Route, cfg: PlanConfig) -> list[Piece]:
    """Cut the route into battery-sized sorties; the route's legs at inner boundaries become the
    transits through home (route.legs is changed in place)."""
    order = np.asarray(route.order[1:], np.int64) - 1
    tour = Tour(np.asarray(home, float), site.ground_z, vp.position[order], np.degrees(vp.yaw[order]),
                np.degrees(vp.pitch[order]), tuple(route.legs))
    pieces = cut_sorties(tour, site.sdsm, cfg.uav, cfg.battery, cfg.geometry.max_altitude_m)
    route.legs = joined_legs(tour, pieces)
    return pieces


def effective_route_config(cfg: PlanConfig) -> RouteConfig:
    """The route config with the fields the plan sets (seed, altitude limit)."""
    return replace(cfg.route, seed=cfg.seed, max_altitude_m=cfg.geometry.max_altitude_m)


def _flight_path(home: np.ndarray, vp: Viewpoints, route: Route) -> FlightPath:
    ids = range(len(vp))
    return FlightPath.build(home, dict(zip(ids, vp.position)), dict(zip(ids, np.degrees(vp.yaw))),
                            dict(zip(ids, np.degrees(vp.pitch))), [o - 1 for o in route.order[1:]], route.legs)


def scored_samples(site: Site, cfg: PlanConfig, geo: Geometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Uniform samples (points, normals) of the visible proxy surface of the site itself (not the obstacles
    around it): what the plan-level scores are computed over."""
    surface = geo.segmentation.mesh if geo is not None else visible_mesh(site.mesh, site.ground_z, cfg.geometry.segment)
    upts, unor = sample_visible_surface(surface, cfg.uniform_per_m2, cfg.max_uniform, cfg.seed)
    if site.area is not None:
        mine = in_targets(upts, site.area.targets)
        upts, unor = upts[mine], unor[mine]
    return upts, unor


def judged_distance(cfg: PlanConfig, camera: Camera, positions: np.ndarray, targets: np.ndarray) -> float:
    """The view distance a plan's views are judged at: the GSD's, or a baseline's own when it had to fly
    higher than the GSD asks (obstacles)."""
    d_ref = camera.distance_for_gsd(cfg.geometry.gsd_m)
    if not get_planner(cfg.planner).primitives:
        d_ref = max(d_ref, float(np.median(np.linalg.norm(targets - positions, axis=1))))
    return d_ref


def _reconstructable(site: Site, vp: Viewpoints, camera: Camera, cfg: PlanConfig, geo: Geometry | None, diag: dict):
    """Share of uniform samples of the visible proxy surface with H >= HT for the plan's views, and the
    plan-level predictor's terms (sgpg.plan.predictor) into diag["predictor"]."""
    upts, unor = scored_samples(site, cfg, geo)
    d_ref = judged_distance(cfg, camera, vp.position, vp.target)
    diag["effective_gsd_m"] = d_ref / camera.fx
    H: list = []
    terms = predict(upts, unor, vp.position, vp.yaw, vp.pitch, camera, cfg.heuristic.dmax_factor * d_ref,
                    cfg.heuristic, site.raycaster, H_out=H)
    Hu = H[0] if H else np.zeros(len(upts))
    diag["uniform_samples"] = int(len(upts))
    diag["h_uniform"] = {"mean": float(Hu.mean()), "median": float(np.median(Hu))} if len(Hu) else {}
    diag["predictor"] = {k: terms[k] for k in ("predicted", "accurate", "registrable_share", "pieces")}
    return reconstructable_fraction(Hu, cfg.heuristic)


def plan(scene_dir: Path, cfg: PlanConfig, progress=None) -> PlanResult:
    """Plan a mission on the scene's proxy (no files written). A plan refused under a margin raised for the
    proxy's deficit says so, naming what the proxy misses."""
    diag: dict = {}
    try:
        return _plan(scene_dir, cfg, diag, progress)
    except PlanningError as exc:
        raised = (diag.get("margin") or {}).get("raised_for")
        if raised:
            raise PlanningError(f"{exc} (the safety margin was raised to {diag['margin']['used_m']:.1f} m because "
                                f"{raised}: give --margin, or plan on a proxy that holds it)") from None
        raise


def _plan(scene_dir: Path, cfg: PlanConfig, diag: dict, progress) -> PlanResult:
    t_start = time.perf_counter()
    camera = get_camera(cfg.camera)
    scene = SceneRecord.from_folder(scene_dir)
    mesh = load_proxy(scene.proxy_path(Path(scene_dir), cfg.proxy))
    check_plan_request(mesh, camera, cfg.geometry, cfg.force)
    cfg = resolve_margin(cfg, scene, diag)
    seconds: dict = {}
    site = build_site(mesh, cfg.geometry.sdsm, scene.ground_z, scene.area)
    vp, geo = _viewpoints(site, camera, cfg, diag, seconds, progress)
    if len(vp) == 0:
        raise PlanningError("no viewpoint could be placed: every target is blocked or out of reach")
    vp = ablate(vp, cfg, diag)
    if progress:
        progress(6, 8, "route")
    t0 = time.perf_counter()
    vp, home, route, flight, pieces = _safe_route(site, vp, cfg, diag, seconds)
    if site.area is not None:
        diag["inside_imported_m"] = check_inside_imported(flight, site.area, cfg.geometry.sdsm.margin_m)
    seconds["route_s"] = time.perf_counter() - t0
    if progress:
        progress(7, 8, "metrics")
    t0 = time.perf_counter()
    cost = path_cost(flight.points, flight.yaw_deg, flight.pitch_deg, flight.photo, cfg.uav)
    recon = _reconstructable(site, vp, camera, cfg, geo, diag)
    seconds["metrics_s"] = time.perf_counter() - t0
    metrics = {"n_viewpoints": int(len(vp)), "path_length_m": cost.length_m, "flight_time_s": cost.time_s,
               "energy_j": cost.energy_j,
               "reconstructable_fraction": recon, "predicted_fraction": diag["predictor"]["accurate"]}
    diag["n_by_primitive"] = {KIND_NAMES[k]: int((vp.kind == k).sum()) for k in KIND_NAMES}
    diag["gsd_on_target_m"] = gsd_on_target(vp, camera)
    if recon < USELESS_BELOW:
        log.warning("this plan is nearly useless: only %.0f%% of the surface is reconstructable (check the GSD, "
                    "the overlap and the proxy's normals)", 100 * recon)
    metrics["n_sorties"] = len(pieces)
    record = plan_record(cfg, camera, vp, route, home, metrics, diag)
    record = replace(record, sorties=_sortie_records(record, pieces, cfg))
    if progress:
        progress(8, 8, "done")
    picture = PlanPicture.from_geometry(geo) if geo is not None else PlanPicture.empty()
    timings = {"planning_time_s": time.perf_counter() - t_start, "stage_seconds": seconds}
    return PlanResult(record, vp, route, home, site, geo, flight, picture, metrics, cfg, timings)


def gsd_on_target(vp: Viewpoints, camera: Camera) -> dict:
    """The one GSD definition every planner is held to: a pixel's footprint along the optical axis at the surface
    the view is aimed at (its target), distance over focal length; its spread over the plan's views."""
    g = np.linalg.norm(vp.target - vp.position, axis=1) / camera.fx
    return {"p10": float(np.percentile(g, 10)), "median": float(np.median(g)), "p90": float(np.percentile(g, 90))}


def _sortie_records(record: PlanRecord, pieces: list[Piece], cfg: PlanConfig) -> tuple[SortieRecord, ...]:
    b = cfg.battery
    out = []
    for i, p in enumerate(pieces):
        out.append(SortieRecord(id=i + 1, route_start=p.start, route_end=p.end, transit_in=p.inbound,
                                transit_out=p.outbound, energy_j=p.energy_eq6_j * b.energy_factor, budget_j=b.budget_j,
                                extra={"viewpoints": p.end - p.start, "energy_eq6_j": p.energy_eq6_j}))
    record = replace(record, sorties=tuple(out))
    flights = FlightPath.sorties_of(record)
    for i, f in enumerate(flights):
        cost = path_cost(f.points, f.yaw_deg, f.pitch_deg, f.photo, cfg.uav)
        out[i].extra.update({"length_m": cost.length_m, "flight_time_s": cost.time_s})
    return tuple(out)


def plan_record(cfg: PlanConfig, camera: Camera, vp: Viewpoints, route: Route, home: np.ndarray, metrics: dict,
                diag: dict) -> PlanRecord:
    """The plan.json record (the file contract plus `home`, `config` and `diagnostics`)."""
    from dataclasses import asdict

    views = tuple(ViewpointRecord(id=i, position=vp.position[i], yaw_deg=float(np.degrees(vp.yaw[i])),
                                  pitch_deg=float(np.degrees(vp.pitch[i])), target=vp.target[i], normal=vp.normal[i],
                                  primitive=KIND_NAMES[int(vp.kind[i])], adjusted=bool(vp.adjusted[i]))
                  for i in range(len(vp)))
    config = {"heuristic": asdict(cfg.heuristic), "submodular": asdict(cfg.submodular),
              "route": asdict(effective_route_config(cfg)), "uav": asdict(cfg.uav), "sdsm": asdict(cfg.geometry.sdsm),
              "battery": asdict(cfg.battery)}
    for section in get_planner(cfg.planner).recorded:
        config[section] = asdict(getattr(cfg, section))
    return PlanRecord(scene="scene", proxy=cfg.proxy, planner=cfg.planner, seed=cfg.seed, camera=dict(camera.to_dict()),
                      gsd_m=cfg.geometry.gsd_m, overlap=(cfg.geometry.forward, cfg.geometry.side), home=home,
                      viewpoints=views, route=tuple(o - 1 for o in route.order[1:]),
                      legs=tuple(np.asarray(l).reshape(-1, 3) for l in route.legs), metrics=metrics, config=config,
                      diagnostics=diag)
