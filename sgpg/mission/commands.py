"""A written mission file read back as the list of things its client will command, in order, with the
client's documented semantics (what `sgpg fly --mission FILE` flies; sim.file_flight runs the steps).

Steps (client-neutral): `goto` a point (ENU) at the current speed, turning on the way to `heading` where the
client does (DJI smoothTransition, Litchi's Custom heading mode, ArduPilot with WP_YAW_BEHAVIOR other than 0
faces along the leg); `speed`; `yaw` to a heading at a rate (None: the client's own, not documented by DJI or
Litchi: the vehicle's); `gimbal` to a pitch (`wait_done`: the client waits for the gimbal, as DJI's and
Litchi's actions in sequence do); `wait` seconds, with `during` the steps ArduPilot runs while it waits (its
do-commands after a navigation command run during the next one: CONDITION_YAW, then the gimbal once the turn
is done, skipped if the wait ends first); `photo` (label: the viewpoint id where the file names it);
`land` (straight down over where the vehicle is).

Client semantics read from each client's documentation and source:
- QGC/PX4: NAV_TAKEOFF climbs over the take-off spot; NAV_WAYPOINT flies to it and turns to param4 (the
  waypoint completes once the heading is reached) at the auto yaw rate MPC_YAWRAUTO_MAX of the file's
  .params (PX4's default 45 deg/s without it); DO_CHANGE_SPEED; DO_GIMBAL_MANAGER_PITCHYAW commands the gimbal and goes on; NAV_DELAY waits;
  IMAGE_START_CAPTURE fires and goes on; NAV_LAND descends.
- QGC/ArduPilot: as PX4 but NAV_WAYPOINT's yaw is ignored; CONDITION_YAW (param2 its rate; 0, ArduPilot's own
  default, is flown at the vehicle's rate) and the gimbal command run during the next NAV_DELAY; the heading
  along legs follows WP_YAW_BEHAVIOR from the file's .params (missing: ArduPilot's default 2, face the next
  waypoint).
- DJI WPML (waylines.wpml): take-off over the spot to the first waypoint; every Placemark flown at its
  waypointSpeed with its heading reached on the way (smoothTransition); the reachPoint action group in
  sequence: rotateYaw, gimbalRotate (waited for), hover, takePhoto; finishAction autoLand lands there.
- Litchi CSV: each row flown at its speed with the heading column reached on the way (Heading Mode Custom, as
  index.json asks); its actions in sequence: rotate aircraft, tilt camera (waited for), stay, take photo; the
  finish action Land (the app setting index.json asks) lands at the last waypoint.
"""

from __future__ import annotations

import csv
import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree

from sgpg.errors import InputError
from sgpg.mission.heights import Heights
from sgpg.mission.readback import to_enu, wpml_namespaces

PX4_YAW_RATE_DPS = 45.0            # MPC_YAWRAUTO_MAX default
ARDUPILOT_FACE_NEXT = 2            # WP_YAW_BEHAVIOR default


@dataclass(frozen=True)
class Step:
    kind: str                              # goto | speed | yaw | gimbal | wait | photo | land
    point: np.ndarray | None = None        # goto: ENU
    value: float = 0.0                     # yaw: heading deg (cw from north); gimbal: pitch deg; wait: s; speed: m/s
    heading: float | None = None           # goto: heading reached along the leg (None: held)
    face_leg: bool = False                 # goto: face along the leg (ArduPilot WP_YAW_BEHAVIOR != 0)
    rate: float | None = None              # yaw: deg/s (None: the vehicle's)
    wait_done: bool = False                # gimbal: wait until it is there
    during: tuple = ()                     # wait: steps run during it (ArduPilot)
    label: str = ""                        # photo: viewpoint id where the file names it


@dataclass(frozen=True)
class FileMission:
    client: str                            # qgc-px4 | qgc-ardupilot | dji | litchi
    path: Path
    steps: tuple[Step, ...]
    speed: float                           # the speed the file starts at, m/s

    @property
    def photos(self) -> int:
        return sum(s.kind == "photo" for s in self.steps)


def _enu(lat, lon, h, kind, heights: Heights, origin) -> np.ndarray:
    return to_enu([lat], [lon], [h], kind, heights, origin)[0]


def read_mission(path: Path, heights: Heights, origin, default_speed: float) -> FileMission:
    """The steps of one written mission file (.plan, .kmz, .csv), or InputError naming what it cannot read."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"mission file {path} does not exist")
    readers = {".plan": _qgc, ".kmz": _wpml, ".csv": _litchi}
    if path.suffix not in readers:
        raise InputError(f"{path.name}: not a mission file sgpg can fly (.plan, .kmz or .csv)")
    try:
        return readers[path.suffix](path, heights, origin, default_speed)
    except (KeyError, ValueError, IndexError, TypeError, zipfile.BadZipFile, etree.XMLSyntaxError,
            json.JSONDecodeError, csv.Error) as exc:
        raise InputError(f"{path.name} cannot be read as a {path.suffix} mission: {type(exc).__name__}: {exc}") from exc


def _qgc(path: Path, heights: Heights, origin, default_speed: float) -> FileMission:
    from sgpg.mission.returns import read_params

    doc = json.loads(path.read_text())
    fw = {12: "px4", 3: "ardupilot"}.get(doc["mission"].get("firmwareType"))
    if fw is None:
        raise InputError(f"{path.name}: firmwareType {doc['mission'].get('firmwareType')} is neither PX4 (12) nor "
                         f"ArduPilot (3)")
    params = path.with_suffix(".params")
    pv = read_params(params.read_text()) if params.is_file() else {}
    yaw_behavior = pv.get("WP_YAW_BEHAVIOR", ARDUPILOT_FACE_NEXT)
    px4_rate = pv.get("MPC_YAWRAUTO_MAX", PX4_YAW_RATE_DPS)
    kind = None
    steps: list[Step] = []
    pending: list[Step] = []                  # ArduPilot do-commands waiting for the next navigation command
    for it in doc["mission"]["items"]:
        cmd, p = it["command"], [float("nan") if v is None else v for v in it["params"]]
        if cmd in (16, 21, 22):
            fr = it["frame"]
            if fr not in (0, 3):
                raise InputError(f"{path.name}: a waypoint in frame {fr}; sgpg flies frames 0 (AMSL) and 3 (relative)")
            kind = "amsl" if fr == 0 else "takeoff"
        if cmd == 22:                          # take-off: straight up over the spot
            steps.append(Step("goto", _enu(p[4], p[5], p[6], kind, heights, origin)))
        elif cmd == 16:
            steps += pending if fw == "px4" else []
            pending = []
            steps.append(Step("goto", _enu(p[4], p[5], p[6], kind, heights, origin),
                              face_leg=fw == "ardupilot" and yaw_behavior != 0))
            if fw == "px4" and math.isfinite(p[3]):
                steps.append(Step("yaw", value=float(p[3]), rate=px4_rate))
        elif cmd == 178:
            steps.append(Step("speed", value=float(p[1])))
        elif cmd == 115:
            (pending if fw == "ardupilot" else steps).append(Step("yaw", value=float(p[0]), rate=(p[1] or None)))
        elif cmd == 1000:
            (pending if fw == "ardupilot" else steps).append(Step("gimbal", value=float(p[0])))
        elif cmd == 93:
            steps.append(Step("wait", value=float(p[0]), during=tuple(pending)))
            pending = []
        elif cmd == 2000:
            steps.append(Step("photo"))
        elif cmd == 21:
            steps.append(Step("land"))
        else:
            raise InputError(f"{path.name}: MAVLink command {cmd} is not one sgpg writes or flies")
    return FileMission(f"qgc-{fw}", path, tuple(steps), float(doc["mission"].get("cruiseSpeed") or default_speed))


def _wpml(path: Path, heights: Heights, origin, default_speed: float) -> FileMission:
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read("wpmz/waylines.wpml"))
    ns = wpml_namespaces(root)
    get = lambda el, k: el.findtext(f"wpml:{k}", namespaces=ns)  # noqa: E731
    folder = root.find("kml:Document/kml:Folder", ns)
    kind = {"relativeToStartPoint": "takeoff", "WGS84": "ellipsoid"}[get(folder, "executeHeightMode")]
    speed = float(get(folder, "autoFlightSpeed") or default_speed)
    steps: list[Step] = []
    for i, pm in enumerate(folder.findall("kml:Placemark", ns)):
        lon, lat = (float(v) for v in pm.findtext("kml:Point/kml:coordinates", namespaces=ns).split(",")[:2])
        at = _enu(lat, lon, float(get(pm, "executeHeight")), kind, heights, origin)
        hp = pm.find("wpml:waypointHeadingParam", ns)
        heading = float(get(hp, "waypointHeadingAngle")) if hp is not None else None
        steps.append(Step("speed", value=float(get(pm, "waypointSpeed") or speed)))
        steps.append(Step("goto", at, heading=None if i == 0 else heading))
        for g in pm.findall("wpml:actionGroup", ns):
            for a in g.findall("wpml:action", ns):
                steps += _wpml_action(get(a, "actionActuatorFunc"), a.find("wpml:actionActuatorFuncParam", ns), ns)
    finish = root.findtext(".//wpml:missionConfig/wpml:finishAction", namespaces=ns)
    if finish == "autoLand":
        steps.append(Step("land"))
    return FileMission("dji", path, tuple(steps), speed)


def _wpml_action(func: str, p, ns) -> list[Step]:
    get = lambda k: p.findtext(f"wpml:{k}", namespaces=ns)  # noqa: E731
    if func == "rotateYaw":
        return [Step("yaw", value=float(get("aircraftHeading")))]
    if func == "gimbalRotate":
        return [Step("gimbal", value=float(get("gimbalPitchRotateAngle")), wait_done=True)]
    if func == "hover":
        return [Step("wait", value=float(get("hoverTime")))]
    if func == "takePhoto":
        suffix = get("fileSuffix") or ""
        return [Step("photo", label=suffix[2:] if suffix.startswith("vp") else "")]
    raise InputError(f"WPML action {func!r} is not one sgpg writes or flies")


def _litchi(path: Path, heights: Heights, origin, default_speed: float) -> FileMission:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise InputError(f"{path.name}: no waypoints")
    steps: list[Step] = []
    for i, r in enumerate(rows):
        if r["altitudemode"] != "0":
            raise InputError(f"{path.name}: row {i + 2} has altitudemode {r['altitudemode']}; sgpg flies 0 (above take-off)")
        at = _enu(float(r["latitude"]), float(r["longitude"]), float(r["altitude(m)"]), "takeoff", heights, origin)
        speed = float(r["speed(m/s)"]) or default_speed
        steps += [Step("speed", value=speed), Step("goto", at, heading=None if i == 0 else float(r["heading(deg)"]))]
        for k in range(1, 16):
            a, v = int(r[f"actiontype{k}"]), float(r[f"actionparam{k}"])
            if a == -1:
                continue
            step = {0: Step("wait", value=v / 1000.0), 1: Step("photo"), 4: Step("yaw", value=v),
                    5: Step("gimbal", value=v, wait_done=True)}.get(a)
            if step is None:
                raise InputError(f"{path.name}: row {i + 2}: Litchi action {a} is not one sgpg writes or flies")
            steps.append(step)
    steps.append(Step("land"))
    return FileMission("litchi", path, tuple(steps), float(rows[0]["speed(m/s)"]) or default_speed)
