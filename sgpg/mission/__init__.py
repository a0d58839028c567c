"""Mission files a drone can fly: QGroundControl .plan (PX4 and ArduPilot), DJI WPML .kmz, Litchi
CSV, one file per sortie (more where a client's waypoint limit needs it), and one GeoJSON of all
sorties; mission/index.json lists every file with its sortie, waypoints, heights and clearance.

Every file is read back after it is written (sgpg.mission.readback) and its polyline, as the client
flies it, is checked against the proxy's safety margin; a file that fails stops the export (the
plan stage then writes nothing).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sgpg.contract.files import dumps
from sgpg.contract.records import SortieRecord, write_text_atomic
from sgpg.errors import PlanningError
from sgpg.mission.config import MissionConfig
from sgpg.mission.geodesy import enu_to_geodetic
from sgpg.mission.geojson import write_geojson
from sgpg.mission.heights import Heights, origin_datum, resolve_heights
from sgpg.mission.litchi import APP_SETTINGS as LITCHI_APP_SETTINGS
from sgpg.mission.litchi import write_litchi
from sgpg.mission.parts import FilePart, client_parts
from sgpg.mission.qgc import write_qgc
from sgpg.mission.readback import read_polylines
from sgpg.mission.returns import for_client, params_text, return_altitude, return_clearance
from sgpg.mission.waypoints import waypoints
from sgpg.mission.wpml import write_wpml
from sgpg.route.clearance import polyline_clearance
from sgpg.route.flightpath import FlightPath
from sgpg.route.stops import FIRST_TURN_DEG

log = logging.getLogger(__name__)

HEIGHT_WORDS = {"takeoff": "above the take-off point", "ellipsoid": "WGS84 ellipsoidal height",
                "amsl": "above mean sea level (EGM96)"}
# client -> (file extension, the heights it can write)
CLIENTS = {"qgc": (".plan", ("takeoff", "amsl")), "dji": (".kmz", ("takeoff", "ellipsoid", "amsl")),
           "litchi": (".csv", ("takeoff",))}


@dataclass(frozen=True)
class ExportContext:
    plan: object                 # PlanRecord
    scene: object                # SceneRecord (with a geodetic origin)
    site: object                 # the planner's Site (SDSM, raycaster)
    planner: object              # PlanConfig
    mission: MissionConfig
    heights: Heights
    margin_m: float
    takeoff_z: float             # the ground under the hover point, ENU (heights above take-off start there)

    @property
    def speed(self) -> float:
        return float(self.planner.uav.cruise_speed_ms)


def plan_sorties(plan) -> tuple:
    """The plan's sorties, or one covering the route for plans written before sorties."""
    if plan.sorties:
        return plan.sorties
    return (SortieRecord(id=1, route_start=0, route_end=len(plan.route), transit_in=np.asarray(plan.legs[0]),
                         transit_out=np.asarray(plan.legs[-1]), energy_j=float(plan.metrics.get("energy_j", 0.0)),
                         budget_j=float("inf")),)


def takeoff_ground_z(plan, scene, raycaster=None) -> float:
    """The ground's height (ENU) under the hover point: the proxy's surface straight below it when a raycaster of
    the proxy is given (a take-off point on a slope or a terrace is not at the scene's ground height), else the
    scene's ground height."""
    home = np.asarray(plan.home, float)
    if raycaster is not None:
        t, _ = raycaster.cast(home.reshape(1, 3), np.array([[0.0, 0.0, -1.0]]))
        if np.isfinite(t[0]):
            return float(home[2] - t[0])
    return float(scene.ground_z)


def takeoff_height(plan, scene, raycaster=None) -> float:
    """The take-off spot's height in the origin's datum (the ground under the hover point)."""
    home = np.asarray(plan.home, float)
    z = takeoff_ground_z(plan, scene, raycaster)
    return float(enu_to_geodetic(np.array([[home[0], home[1], z]]), scene.origin)[0, 2])


def _file_name(client: str, tag: str, fp: FilePart, ext: str) -> str:
    part = f"_p{fp.part}" if fp.parts > 1 else ""
    return f"{client}{tag}_s{fp.sortie:02d}{part}{ext}"


def _client_heights(ctx: ExportContext, client: str) -> Heights:
    ok = CLIENTS[client][1]
    if ctx.heights.ref in ok:
        return ctx.heights
    log.warning("%s files have no %s heights: they are written %s", client, ctx.heights.ref, HEIGHT_WORDS["takeoff"])
    return replace(ctx.heights, ref="takeoff")


def _write_client(ctx: ExportContext, client: str, limit: int, out: Path) -> list[dict]:
    ext = CLIENTS[client][0]
    heights = _client_heights(ctx, client)
    parts = client_parts(ctx.plan, plan_sorties(ctx.plan), ctx.site, ctx.planner.uav, ctx.planner.battery,
                         ctx.planner.geometry.max_altitude_m, "qgc" if client == "qgc" else client, limit, ctx.margin_m)
    m, rows = ctx.mission, []
    home = np.asarray(ctx.plan.home, float)
    for fp in parts:
        wps = waypoints(fp.flight, ctx.scene.origin, heights, ctx.planner.uav)
        note = {"sortie": fp.sortie, "part": fp.part, "parts": fp.parts, "heights": HEIGHT_WORDS[heights.ref],
                "photos": wps.photos}
        rtl = return_altitude(fp.flight.points, home, ctx.site.sdsm, ctx.takeoff_z)
        if client == "qgc":
            for fw in ("px4", "ardupilot"):
                name = _file_name(client, f"_{fw}", fp, ext)
                alt = for_client(rtl, fw, name)
                n = write_qgc(wps, out / name, fw, ctx.speed, ctx.planner.uav.yaw_rate_dps, note | {"firmware": fw})
                params = name.removesuffix(ext) + ".params"
                write_text_atomic(out / params, params_text(fw, alt, f"sgpg: return altitude, lost-link actions and "
                                                                     f"yaw rate for {name} (load before flying it)",
                                                            ctx.planner.uav.yaw_rate_dps))
                rows.append({"file": name, "client": f"qgc-{fw}", "items": n} | note
                            | {"waypoints": len(wps), "return_altitude_m": alt, "params": params})
        elif client == "dji":
            name = _file_name(client, "", fp, ext)
            alt = for_client(rtl, "dji", name)
            text = f"sgpg: sortie {fp.sortie}, part {fp.part} of {fp.parts}; heights {HEIGHT_WORDS[heights.ref]}"
            n = write_wpml(wps, out / name, ctx.speed, alt, m.dji_aircraft, text)
            rows.append({"file": name, "client": f"dji-wpml-{m.dji_aircraft}", "waypoints": n} | note
                        | {"return_altitude_m": alt})
        else:
            name = _file_name(client, "", fp, ext)
            n = write_litchi(wps, out / name, ctx.speed)
            rows.append({"file": name, "client": "litchi", "waypoints": n} | note
                        | {"return_altitude_m": rtl, "return_altitude_in": "the Litchi app's RTH altitude setting",
                           "app_settings": LITCHI_APP_SETTINGS})
    return rows


def file_clearance(path: Path, lines: list[np.ndarray], home: np.ndarray, raycaster) -> tuple[float, list]:
    """A written file's flown polylines (read back): the smallest distance to the mesh and where."""
    worst, where = np.inf, []
    for line in lines:
        for end in (line[0], line[-1]):
            if np.linalg.norm(end[:2] - home[:2]) > 0.5:
                raise PlanningError(f"{path.name} does not start and end over the take-off spot")
        d, at = polyline_clearance(raycaster, line)
        if d < worst:
            worst, where = d, np.round(at, 1).tolist()
    return float(worst), where


def file_return_clearance(lines: list[np.ndarray], home: np.ndarray, altitude_abs: float,
                          raycaster) -> tuple[float, list]:
    """The smallest distance to the mesh of the ways home from a file's flown polylines at a return altitude."""
    worst, where = np.inf, []
    for line in lines:
        d, at = return_clearance(line, home, altitude_abs, raycaster)
        if d < worst:
            worst, where = d, at
    return float(worst), where


def _check_file(ctx: ExportContext, path: Path, row: dict) -> dict:
    home = np.asarray(ctx.plan.home, float)
    lines = read_polylines(path, ctx.heights, ctx.scene.origin)
    d, at = file_clearance(path, lines, home, ctx.site.raycaster)
    if d < ctx.margin_m - 0.05:
        raise PlanningError(f"{path.name}, read back, flies {d:.2f} m from the proxy at {at}, inside the "
                            f"{ctx.margin_m:g} m margin")
    out = {"min_clearance_to_proxy_m": round(d, 3)}
    if "return_altitude_m" in row:
        r, where = file_return_clearance(lines, home, ctx.takeoff_z + row["return_altitude_m"], ctx.site.raycaster)
        if r < ctx.margin_m - 0.05:
            raise PlanningError(f"{path.name}: the way home at its {row['return_altitude_m']:g} m return altitude "
                                f"passes {r:.2f} m from the proxy at {where}, inside the {ctx.margin_m:g} m margin")
        out["min_return_clearance_to_proxy_m"] = round(r, 3)
    return out


def mission_checks(folder: Path, plan, scene, raycaster, geoid_grid: str = MissionConfig().geoid_grid) -> list[dict]:
    """Every file that mission/index.json lists, read back once: its smallest distance to the mesh (and where);
    for a file with a return altitude also the altitude the file makes the vehicle return at (its .params or
    KMZ, or the index for Litchi, whose app must be set to it), the smallest distance of the way home from
    every point of its flight at that altitude, and whether its lost-link action returns."""
    from sgpg.contract.records import read_json_file
    from sgpg.mission.returns import written_return

    index = read_json_file(Path(folder) / "index.json")
    heights = resolve_heights("takeoff", scene, takeoff_height(plan, scene, raycaster), geoid_grid)
    ground = takeoff_ground_z(plan, scene, raycaster)
    home = np.asarray(plan.home, float)
    out = []
    for row in index.get("files", []):
        path = Path(folder) / row["file"]
        lines = read_polylines(path, heights, scene.origin)
        d, at = file_clearance(path, lines, home, raycaster)
        check = {"file": row["file"], "clearance_m": d, "at": at}
        if "return_altitude_m" in row:
            alt, lost_link = written_return(path, row)
            r, where = (file_return_clearance(lines, home, ground + alt, raycaster) if alt is not None
                        else (float("-inf"), []))
            check["return"] = {"altitude_m": alt, "clearance_m": r, "at": where, "lost_link_problem": lost_link,
                               "set_in_app": row.get("return_altitude_in")}
        out.append(check)
    return out


def check_mission_request(mission_cfg: MissionConfig, scene) -> None:
    """InputError now, before planning, if the asked heights cannot be written for this scene."""
    resolve_heights(mission_cfg.altitude_ref, scene, float(scene.origin[2]), mission_cfg.geoid_grid)


def _stop_row(uav) -> dict:
    return {"settle_s": uav.settle_s, "shoot_s": uav.shoot_s, "yaw_rate_dps": uav.yaw_rate_dps,
            "gimbal_rate_dps": uav.gimbal_rate_dps, "first_turn_deg": FIRST_TURN_DEG,
            "model": "turn, then gimbal, then settle, shoot, hold (sgpg.route.stops)"}


def export_plan(plan, scene, site, planner_cfg, mission_cfg: MissionConfig, out: Path) -> dict:
    """Write every client's files for `plan` (a PlanRecord) into folder `out`; returns the index."""
    out = Path(out)
    heights = resolve_heights(mission_cfg.altitude_ref, scene, takeoff_height(plan, scene, site.raycaster),
                              mission_cfg.geoid_grid)
    ctx = ExportContext(plan, scene, site, planner_cfg, mission_cfg, heights, float(site.sdsm.margin_m),
                        takeoff_ground_z(plan, scene, site.raycaster))
    limits = {"qgc": mission_cfg.qgc_max_items, "dji": mission_cfg.wpml_max_waypoints,
              "litchi": mission_cfg.litchi_max_waypoints}
    rows = []
    for client, limit in limits.items():
        rows += _write_client(ctx, client, limit, out)
    sortie_wps = [waypoints(f, scene.origin, heights) for f in FlightPath.sorties_of(plan)]
    write_geojson(sortie_wps, out / "mission.geojson", {v.id: v.primitive for v in plan.viewpoints}, heights.datum)
    rows.append({"file": "mission.geojson", "client": "geojson", "sorties": len(sortie_wps)})
    for r in rows:
        r.update(_check_file(ctx, out / r["file"], r))
    index = {"format": 1, "altitude_reference": heights.ref, "origin_height_reference": origin_datum(scene),
             "photo_stop": _stop_row(planner_cfg.uav), "sorties": len(plan_sorties(plan)), "files": rows}
    write_text_atomic(out / "index.json", dumps(index))
    log.info("mission files: %d for %d sorties, closest to the proxy %.2f m", len(rows), index["sorties"],
             min(r["min_clearance_to_proxy_m"] for r in rows))
    return index
