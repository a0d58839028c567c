"""Fly a written mission file, not the plan: `fly_file(mission, plan, scene_dir, out_dir, config)`.

The file is read into its client's steps (sgpg.mission.commands) and the simulated vehicle does what they
command, in order: it flies its body (the aircraft's position, as every client flies its GNSS position) to
each waypoint at the file's speed, turns at the client's rate where the client turns, moves the gimbal,
waits, fires the camera where the file says and lands. Nothing comes from the plan's viewpoints except the
check that each photo is one of them (the nearest planned viewpoint within MATCH_M of the waypoint, with the
heading and pitch commanded last) and the errors reported against it. One file is one battery.

The summary (summary.json) gives the flight time and energy against the sortie's sizing (plan.json's
`sorties`, for a file that is a whole sortie), the share of the battery left at landing against the reserve,
and the photos' position and attitude errors against the planned viewpoints.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import numpy as np

from sgpg.contract.files import dumps
from sgpg.contract.records import PlanRecord, write_text_atomic
from sgpg.errors import InputError
from sgpg.mission.commands import FileMission, Step
from sgpg.route.stops import angle_diff_deg
from sim.config import FlightConfig
from sim.flight import rig
from sim.mission import heading_enu
from sim.physics import Crash

log = logging.getLogger(__name__)

MATCH_M = 1.0                 # a photo's waypoint is at most this far from its planned viewpoint (merges: 0.6 m)


def match_photos(mission: FileMission, plan: PlanRecord) -> list:
    """The planned viewpoint of each photo of the file, in order, or InputError when a photo is not the plan's."""
    vps = list(plan.viewpoints)
    pos = np.array([v.position for v in vps], float).reshape(-1, 3)
    by_id = plan.by_id
    at, yaw, pitch, out = None, None, None, []
    for st in _flat(mission.steps):
        if st.kind == "goto":
            at = st.point
        elif st.kind == "yaw":
            yaw = st.value
        elif st.kind == "gimbal":
            pitch = st.value
        elif st.kind == "photo":
            if st.label.isdigit() and int(st.label) in by_id:
                out.append(by_id[int(st.label)])
                continue
            near = np.flatnonzero(np.linalg.norm(pos - at, axis=1) <= MATCH_M) if at is not None and len(pos) else []
            if not len(near):
                d = float(np.linalg.norm(pos - at, axis=1).min()) if at is not None and len(pos) else float("inf")
                raise InputError(f"{mission.path.name} is not a mission of this plan: its photo {len(out) + 1} at "
                                 f"{np.round(at, 1).tolist() if at is not None else None} is {d:.1f} m from the "
                                 f"nearest planned viewpoint")
            cost = [(float(angle_diff_deg(vps[i].yaw_deg, yaw if yaw is not None else vps[i].yaw_deg))
                     + abs(vps[i].pitch_deg - (pitch if pitch is not None else vps[i].pitch_deg)), i) for i in near]
            out.append(vps[min(cost)[1]])
    return out


def _flat(steps):
    for st in steps:
        yield st
        yield from st.during


class Flier:
    """Runs a file's steps on a rig; counts the photos and what the client skipped."""

    def __init__(self, r, targets: list, progress=None):
        self.r, self.targets, self.progress = r, targets, progress
        self.cur = r.physics.p_ref.copy()
        self.shots, self.skipped_gimbal = 0, 0
        self.pitch = 0.0

    def run(self, steps) -> None:
        for st in steps:
            getattr(self, f"_{st.kind}")(st)

    def _speed(self, st: Step) -> None:
        self.r.physics.motion = replace(self.r.physics.motion, cruise_speed_ms=float(st.value))

    def _goto(self, st: Step) -> None:
        p = np.asarray(st.point, float)
        heading = heading_enu(st.heading) if st.heading is not None else None
        d = p - self.cur
        if st.face_leg and np.linalg.norm(d[:2]) > 0.5:
            heading = float(np.arctan2(d[1], d[0]))
        self.r.physics.segment(self.cur, p, heading)
        self.cur = p

    def _yaw(self, st: Step) -> None:
        self.r.physics.turn(heading_enu(st.value), st.rate)

    def _gimbal(self, st: Step) -> None:
        self.pitch = float(np.radians(st.value))
        self.r.vehicle.set_gimbal_pitch(self.pitch)
        if st.wait_done:
            self.r.physics.wait_gimbal(self.pitch)

    def _wait(self, st: Step) -> None:
        yaws = [s for s in st.during if s.kind == "yaw"]
        gimbals = [s for s in st.during if s.kind == "gimbal"]
        if not st.during:
            self.r.physics.hold(st.value)
            return
        target = heading_enu(yaws[0].value) if yaws else None
        rate = yaws[0].rate if yaws else None

        def reached():                    # ArduPilot: the gimbal command runs once the turn is done
            for g in gimbals:
                self._gimbal(replace(g, wait_done=False))

        done = self.r.physics.hold_turning(st.value, target, rate, on_reached=reached)
        if done is None and gimbals:
            self.skipped_gimbal += 1
            log.warning("the wait ended before the turn: the gimbal command after it was not run")

    def _photo(self, st: Step) -> None:
        vp = self.targets[self.shots]
        self.r.shutter(vp, self.r.physics, self.r.physics.steady(self.pitch), {})
        self.shots += 1
        if self.progress:
            self.progress(self.shots, len(self.targets), "photos")

    def _land(self, st: Step) -> None:
        ground = np.array([self.cur[0], self.cur[1], self.r.ground_z + 0.3])
        self.r.physics.phase = "landing"
        self.r.physics.segment(self.cur, ground)
        self.cur = ground
        self.r.physics.hold(1.0)


def _errors(captures) -> dict:
    pos = np.array([c.extra["position_error_m"] for c in captures], float)
    yaw = np.array([float(angle_diff_deg(c.yaw_deg, c.extra["yaw_commanded_deg"])) for c in captures], float)
    pitch = np.array([abs(c.pitch_deg - c.extra["pitch_commanded_deg"]) for c in captures], float)

    def stats(a: np.ndarray) -> dict:
        return ({"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "max": float(a.max())} if len(a)
                else {"mean": None, "p95": None, "max": None})
    return {"position_m": stats(pos), "yaw_deg": stats(yaw), "pitch_deg": stats(pitch),
            "unsettled": int(sum(not c.extra.get("settled", True) for c in captures))}


def _sizing(plan: PlanRecord, index_row: dict | None) -> dict:
    """The file's sortie as the plan sized it (a whole sortie only: a part was cut again for the client)."""
    if not index_row or index_row.get("parts", 1) != 1:
        return {}
    s = next((s for s in plan.sorties if s.id == index_row.get("sortie")), None)
    if s is None:
        return {}
    reserve = plan.config.get("battery", {}).get("reserve", 0.25)
    return {"sortie": s.id, "sized_energy_j": s.energy_j, "budget_j": s.budget_j,
            "battery_j": s.budget_j / max(1.0 - reserve, 1e-9), "reserve": reserve,
            "sized_flight_time_s": s.extra.get("flight_time_s")}


def fly_file(mission: FileMission, plan: PlanRecord, scene_dir: Path, out_dir: Path,
             config: FlightConfig = FlightConfig(), index_row: dict | None = None, progress=None) -> dict:
    """Fly one written mission file in the scene; writes out_dir/ (captures.json, telemetry.csv, images unless
    poses_only, summary.json last) and returns the summary."""
    targets = match_photos(mission, plan)
    r = rig(plan, scene_dir, out_dir, config)
    try:
        r.physics.motion = replace(r.physics.motion, cruise_speed_ms=mission.speed)
        r.physics.phase = "mission"
        r.shutter.rtk.new_fix()                       # one file, one battery, one RTK fix
        fl = Flier(r, targets, progress)
        status, crash_at = "ok", None
        try:
            fl.run(mission.steps)
        except Crash as c:
            status, crash_at = "crashed", c.location
            log.error("crashed at %s after %d photos", np.round(crash_at, 2).tolist(), fl.shots)
        size = _sizing(plan, index_row)
        summary = {"file": mission.path.name, "client": mission.client, "status": status, "crash_location": crash_at,
                   "photos": fl.shots, "photos_in_file": mission.photos, "flight_time_s": r.physics.t,
                   "energy_j": r.physics.energy, "gimbal_commands_skipped": fl.skipped_gimbal,
                   "errors": _errors(r.recorder.captures), "seed": config.seed,
                   "poses_only": config.poses_only} | size
        if size:
            summary |= {"energy_ratio_to_sized": r.physics.energy / max(size["sized_energy_j"], 1e-9),
                        "left_share": 1.0 - r.physics.energy / size["battery_j"]}
            summary["above_reserve"] = summary["left_share"] >= size["reserve"]
        r.recorder.write_tables()
        write_text_atomic(r.recorder.files.summary, dumps(summary))
        return summary
    finally:
        r.world.close()


def fly_run_file(run: Path, file: Path, out: Path | None = None, config: FlightConfig = FlightConfig(),
                 progress=None) -> tuple[dict, Path]:
    """Fly one mission file of run folder RUN (its plan.json, scene and mission/index.json); (summary, folder)."""
    from sgpg.contract.paths import RunPaths
    from sgpg.contract.records import SceneRecord, read_json_file
    from sgpg.mission import takeoff_height
    from sgpg.mission.commands import read_mission
    from sgpg.mission.config import MissionConfig
    from sgpg.mission.heights import resolve_heights

    paths = RunPaths(run)
    if not paths.plan_json.is_file():
        raise InputError(f"{run} has no plan.json: plan it first (sgpg plan --out {run})")
    from sgpg.geometry.raycast import Raycaster
    from sgpg.site.proxy import load_proxy

    plan = PlanRecord.from_json(paths.plan_json)
    scene = SceneRecord.from_folder(paths.scene)
    proxy = Raycaster(load_proxy(scene.proxy_path(paths.scene, plan.proxy)))      # the take-off height the export used
    heights = resolve_heights("takeoff", scene, takeoff_height(plan, scene, proxy), MissionConfig().geoid_grid)
    uav = plan.config.get("uav") or {}
    mission = read_mission(Path(file), heights, scene.origin, float(uav.get("cruise_speed_ms", 5.0)))
    index = paths.mission / "index.json"
    rows = read_json_file(index).get("files", []) if index.is_file() else []
    row = next((r for r in rows if r.get("file") == Path(file).name), None)
    out = Path(out) if out is not None else paths.mission_flight(Path(file).name)
    out.mkdir(parents=True, exist_ok=True)
    return fly_file(mission, plan, paths.scene, out, config, row, progress), out
