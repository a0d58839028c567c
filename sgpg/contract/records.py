"""The run folder's documents as typed, validated records: plan.json, captures.json, metrics.json and
scene.json (docs/ARCHITECTURE.md, "File contracts").

`from_json` reads a file and checks every key the pipeline relies on (presence, type, finiteness,
range, cross-references such as route ids, and that every path stays inside its folder); a damaged
or hand-edited file is refused with one line naming the file and the key. `write` writes
atomically (a temporary file renamed into place). Keys a record does not know are carried along
unchanged (`extra`), so that other tools may add their own.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sgpg.contract.files import dumps
from sgpg.contract.paths import RunPaths, SceneFiles, inside
from sgpg.contract.status import Outcome
from sgpg.contract.validate import Doc, matrix, number, vector
from sgpg.errors import InputError

PLAN_FORMAT = 1
SCENE_FORMAT = 1
METRICS_FORMAT = 1
CAPTURES_FORMAT = 1           # recorded in flight/summary.json: captures.json itself is a plain list
PRIMITIVES = ("polygon", "line", "point", "grid")
LEGS_NOTE = "legs[0]: home -> route[0]; legs[k]: route[k-1] -> route[k]; legs[-1]: route[-1] -> home"


def read_json_file(path: Path):
    """Parsed JSON of a file, with one-line errors for what users actually hit."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path} is a directory, not a JSON file")
    if not path.is_file():
        raise InputError(f"{path} does not exist")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {path}: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        hint = " (truncated?)" if exc.pos >= len(text.rstrip()) - 1 else ""
        raise InputError(f"{path} is not valid JSON{hint}: {exc.msg} at line {exc.lineno}") from None


def read_plan_timings(paths: RunPaths) -> dict:
    """The planner's wall-clock seconds (planning/timings.json: planning_time_s, stage_seconds), or {} when
    the run has none or they cannot be read (times are for people, never for a decision)."""
    try:
        doc = read_json_file(paths.plan_timings) if paths.plan_timings.is_file() else {}
    except InputError:
        return {}
    return doc if isinstance(doc, dict) else {}


def write_text_atomic(path: Path, text: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _known(obj: dict, keys) -> dict:
    return {k: v for k, v in obj.items() if k not in keys}


# -- plan.json ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ViewpointRecord:
    id: int
    position: np.ndarray          # (3,) world ENU, camera centre
    yaw_deg: float                # clockwise from north
    pitch_deg: float              # 0 level, -90 down
    target: np.ndarray            # (3,) world ENU
    normal: np.ndarray            # (3,) unit, world ENU
    primitive: str
    adjusted: bool = False

    @staticmethod
    def from_dict(v, where: str) -> "ViewpointRecord":
        d = Doc(v, where)
        return ViewpointRecord(d.int("id", 0), d.vec("position"), d.num("yaw_deg", -180.0, 180.0),
                               d.num("pitch_deg", -90.0, 90.0), d.vec("target"), d.vec("normal"),
                               d.str("primitive", PRIMITIVES), bool(d.bool("adjusted", optional=True)))

    def to_dict(self) -> dict:
        return {"id": self.id, "position": self.position, "yaw_deg": self.yaw_deg, "pitch_deg": self.pitch_deg,
                "target": self.target, "normal": self.normal, "primitive": self.primitive, "adjusted": self.adjusted}


@dataclass(frozen=True)
class PlanRecord:
    scene: str
    proxy: str
    planner: str
    seed: int
    camera: dict                  # width, height, fx, fy, cx, cy (pixels) and the preset name
    gsd_m: float
    overlap: tuple[float, float]  # forward, side
    home: np.ndarray              # (3,) take-off hover point, world ENU
    viewpoints: tuple[ViewpointRecord, ...]
    route: tuple[int, ...]        # viewpoint ids in flight order
    legs: tuple[np.ndarray, ...]  # len(route) + 1 arrays (k, 3) of intermediate points
    metrics: dict
    config: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)
    sorties: tuple[SortieRecord, ...] = ()    # empty: one flight (plans from before sorties)
    format: int = PLAN_FORMAT
    extra: dict = field(default_factory=dict)

    KEYS = ("format", "scene", "proxy", "planner", "seed", "camera", "gsd_m", "overlap", "home", "viewpoints",
            "route", "legs", "legs_note", "metrics", "config", "diagnostics", "sorties")

    def viewpoint(self, vid: int) -> ViewpointRecord:
        return self.by_id[vid]

    @property
    def by_id(self) -> dict[int, ViewpointRecord]:
        return {v.id: v for v in self.viewpoints}

    @staticmethod
    def from_dict(obj, where: str = "plan.json") -> "PlanRecord":
        d = Doc(obj, where)
        fmt = d.int("format", 1, optional=True) or 1      # plans written by other tools may leave it out
        if fmt > PLAN_FORMAT:
            raise InputError(f"{where}: format {fmt} is newer than this sgpg reads ({PLAN_FORMAT}); upgrade sgpg")
        cam = camera_dict(d.sub("camera"))
        ov = d.sub("overlap")
        vps = tuple(ViewpointRecord.from_dict(v, f"{where}.viewpoints[{i}]") for i, v in enumerate(d.list("viewpoints")))
        ids = [v.id for v in vps]
        if len(set(ids)) != len(ids):
            raise InputError(f"{where}: viewpoint ids are not unique")
        route = tuple(_route(d.list("route"), set(ids), where))
        legs = _legs(d.list("legs", optional=True) or [], len(route), where)
        return PlanRecord(d.str("scene"), d.str("proxy"), d.str("planner"), d.int("seed", optional=True) or 0, cam,
                          d.num("gsd_m", 0.0, 10.0, open_lo=True),
                          (ov.num("forward", 0.0, 1.0, open_lo=True), ov.num("side", 0.0, 1.0, open_lo=True)),
                          d.vec("home"), vps, route, legs, d.dict("metrics", optional=True) or {},
                          d.dict("config", optional=True) or {}, d.dict("diagnostics", optional=True) or {},
                          _sorties(d.list("sorties", optional=True), route, legs, d.vec("home"), where), fmt,
                          _known(obj, PlanRecord.KEYS))

    @staticmethod
    def from_json(path: Path) -> "PlanRecord":
        return PlanRecord.from_dict(read_json_file(path), str(path))

    def to_dict(self) -> dict:
        out = {"format": self.format, "scene": self.scene, "proxy": self.proxy, "planner": self.planner,
               "seed": self.seed, "camera": self.camera, "gsd_m": self.gsd_m,
               "overlap": {"forward": self.overlap[0], "side": self.overlap[1]}, "home": self.home,
               "viewpoints": [v.to_dict() for v in self.viewpoints], "route": list(self.route),
               "legs": [np.asarray(l).tolist() for l in self.legs], "legs_note": LEGS_NOTE,
               "metrics": self.metrics, "config": self.config, "diagnostics": self.diagnostics}
        if self.sorties:
            out["sorties"] = [s.to_dict() for s in self.sorties]
        return out | self.extra

    def write(self, path: Path) -> None:
        write_text_atomic(path, dumps(self.to_dict()))


def camera_dict(d: Doc) -> dict:
    out = {k: d.num(k, 0.0, 1e6, open_lo=True) for k in ("fx", "fy", "cx", "cy")}
    out = {"width": d.int("width", 1), "height": d.int("height", 1)} | out
    name = d.str("name", optional=True)
    return ({"name": name} if name else {}) | out | _known(d.obj, ("name", "width", "height", "fx", "fy", "cx", "cy"))


def _route(route: list, ids: set, where: str) -> list[int]:
    for k, r in enumerate(route):
        if isinstance(r, bool) or not isinstance(r, int):
            raise InputError(f"{where}.route[{k}]: expected a viewpoint id, got {r!r}")
        if r not in ids:
            raise InputError(f"{where}.route[{k}]: viewpoint {r} does not exist")
    if len(set(route)) != len(route):
        raise InputError(f"{where}.route visits a viewpoint twice")
    return route


def _legs(legs: list, n_route: int, where: str) -> tuple[np.ndarray, ...]:
    if not legs:
        return tuple(np.zeros((0, 3)) for _ in range(n_route + 1))
    if len(legs) != n_route + 1:
        raise InputError(f"{where}.legs: expected {n_route + 1} legs (one per route step and the return), got {len(legs)}")
    return tuple(_points(leg, f"{where}.legs[{k}]") for k, leg in enumerate(legs))


def _points(v, where: str) -> np.ndarray:
    if not isinstance(v, list):
        raise InputError(f"{where}: expected a list of points")
    return np.array([vector(p, f"{where}[{i}]") for i, p in enumerate(v)]).reshape(-1, 3)


@dataclass(frozen=True)
class SortieRecord:
    """One battery's flight: route[route_start:route_end] from home and back (sgpg.route.sorties)."""
    id: int
    route_start: int
    route_end: int
    transit_in: np.ndarray        # (k, 3) intermediate points home -> route[route_start]
    transit_out: np.ndarray       # (k, 3) intermediate points route[route_end - 1] -> home
    energy_j: float               # calibrated (Eq. 6 x energy factor), take-off and landing included
    budget_j: float
    extra: dict = field(default_factory=dict)

    KEYS = ("id", "route_start", "route_end", "transit_in", "transit_out", "energy_j", "budget_j")

    @staticmethod
    def from_dict(v, where: str) -> "SortieRecord":
        d = Doc(v, where)
        return SortieRecord(d.int("id", 1), d.int("route_start", 0), d.int("route_end", 1),
                            _points(d.list("transit_in"), f"{where}.transit_in"),
                            _points(d.list("transit_out"), f"{where}.transit_out"),
                            d.num("energy_j", 0.0), d.num("budget_j", 0.0, open_lo=True), _known(v, SortieRecord.KEYS))

    def to_dict(self) -> dict:
        return {"id": self.id, "route_start": self.route_start, "route_end": self.route_end,
                "transit_in": self.transit_in.tolist(), "transit_out": self.transit_out.tolist(),
                "energy_j": self.energy_j, "budget_j": self.budget_j} | self.extra


def _sorties(items: list | None, route: tuple, legs: tuple, home: np.ndarray, where: str) -> tuple[SortieRecord, ...]:
    """Sorties that cover the route in order, their transits matching the legs they replace."""
    sorties = tuple(SortieRecord.from_dict(v, f"{where}.sorties[{i}]") for i, v in enumerate(items or ()))
    at = 0
    for k, s in enumerate(sorties):
        w = f"{where}.sorties[{k}]"
        if s.route_start != at or s.route_end <= s.route_start or s.route_end > len(route):
            raise InputError(f"{w}: route_start/route_end must continue the previous sortie and stay within the route")
        if k > 0 and not _same(legs[at], np.vstack([sorties[k - 1].transit_out, home[None], s.transit_in])):
            raise InputError(f"{where}.legs[{at}] is not sortie {k}'s transit home and sortie {k + 1}'s transit out")
        at = s.route_end
    if sorties and at != len(route):
        raise InputError(f"{where}.sorties cover {at} of the {len(route)} route steps")
    if sorties and not (_same(legs[0], sorties[0].transit_in) and _same(legs[-1], sorties[-1].transit_out)):
        raise InputError(f"{where}: the first and last sortie's transits must be legs[0] and legs[-1]")
    return sorties


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.allclose(a, b, atol=1e-6))


# -- captures.json -----------------------------------------------------------------------------
@dataclass(frozen=True)
class CaptureRecord:
    image: str                    # relative to flight/
    viewpoint_id: int
    position_commanded: np.ndarray
    position_actual: np.ndarray   # camera centre at the shutter, world ENU
    position_reported: np.ndarray  # what reconstruction is given (with simulated RTK noise)
    cam_from_world: np.ndarray    # (3, 4)
    yaw_deg: float
    pitch_deg: float
    t_s: float
    energy_j: float
    extra: dict = field(default_factory=dict)

    KEYS = ("image", "viewpoint_id", "position_commanded", "position_actual", "position_reported", "cam_from_world",
            "yaw_deg", "pitch_deg", "t_s", "energy_j")

    @staticmethod
    def from_dict(obj, where: str, flight_dir: Path) -> "CaptureRecord":
        d = Doc(obj, where)
        name = d.str("image")
        inside(flight_dir, name, f"{where}.image")
        return CaptureRecord(name, d.int("viewpoint_id", 0), d.vec("position_commanded"), d.vec("position_actual"),
                             d.vec("position_reported"), matrix(d.list("cam_from_world"), f"{where}.cam_from_world", 3, 4),
                             d.num("yaw_deg", -180.0, 180.0), d.num("pitch_deg", -90.0, 90.0), d.num("t_s", 0.0),
                             d.num("energy_j", 0.0), _known(obj, CaptureRecord.KEYS))

    def to_dict(self) -> dict:
        return {"image": self.image, "viewpoint_id": self.viewpoint_id, "position_commanded": self.position_commanded,
                "position_actual": self.position_actual, "position_reported": self.position_reported,
                "cam_from_world": self.cam_from_world, "yaw_deg": self.yaw_deg, "pitch_deg": self.pitch_deg,
                "t_s": self.t_s, "energy_j": self.energy_j} | self.extra

    def path(self, flight_dir: Path) -> Path:
        return inside(flight_dir, self.image, "image")

    @property
    def image_name(self) -> str:
        """The name relative to flight/images/ (what COLMAP sees)."""
        p = Path(self.image)
        return str(Path(*p.parts[1:])) if p.parts and p.parts[0] == "images" and len(p.parts) > 1 else self.image


def read_captures(path: Path) -> list[CaptureRecord]:
    obj = read_json_file(path)
    if not isinstance(obj, list):
        raise InputError(f"{path}: expected a list of captures, got {type(obj).__name__}")
    caps = [CaptureRecord.from_dict(c, f"{path}[{i}]", Path(path).parent) for i, c in enumerate(obj)]
    names = [c.image for c in caps]
    if len(set(names)) != len(names):
        raise InputError(f"{path}: an image is listed twice")
    return caps


def write_captures(path: Path, caps: list[CaptureRecord]) -> None:
    write_text_atomic(path, dumps([c.to_dict() for c in caps]))


# -- metrics.json ------------------------------------------------------------------------------
@dataclass(frozen=True)
class MetricsRecord:
    status: str
    precision: dict               # threshold in metres as a string -> fraction 0..1
    recall: dict
    fscore: dict
    precision_90_m: float | None
    recall_90_m: float | None
    n_images: int
    n_registered: int
    extra: dict = field(default_factory=dict)
    format: int = METRICS_FORMAT

    KEYS = ("format", "status", "precision", "recall", "fscore", "precision_90_m", "recall_90_m", "n_images",
            "n_registered")

    @staticmethod
    def from_dict(obj, where: str = "metrics.json") -> "MetricsRecord":
        d = Doc(obj, where)
        curves = {k: _curve(d.dict(k, optional=True) or {}, f"{where}.{k}") for k in ("precision", "recall", "fscore")}
        return MetricsRecord(d.str("status"), curves["precision"], curves["recall"], curves["fscore"],
                             d.num("precision_90_m", 0.0, optional=True), d.num("recall_90_m", 0.0, optional=True),
                             d.int("n_images", 0, optional=True) or 0, d.int("n_registered", 0, optional=True) or 0,
                             _known(obj, MetricsRecord.KEYS), d.int("format", 1, optional=True) or 1)

    @staticmethod
    def from_json(path: Path) -> "MetricsRecord":
        return MetricsRecord.from_dict(read_json_file(path), str(path))

    @property
    def ok(self) -> bool:
        return Outcome.of(self.status).ok

    def to_dict(self) -> dict:
        return {"format": self.format, "status": self.status, "precision": self.precision, "recall": self.recall,
                "fscore": self.fscore, "precision_90_m": self.precision_90_m, "recall_90_m": self.recall_90_m,
                "n_images": self.n_images, "n_registered": self.n_registered} | self.extra

    def write(self, path: Path) -> None:
        write_text_atomic(path, dumps(self.to_dict()))


def _curve(obj: dict, where: str) -> dict:
    out = {}
    for k, v in obj.items():
        number(float(k) if _is_float(k) else None, f"{where} threshold {k!r}", 0.0)
        out[k] = number(v, f"{where}[{k!r}]", 0.0, 1.0)
    return out


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


# -- scene.json --------------------------------------------------------------------------------
@dataclass(frozen=True)
class CutArea:
    """scene.json "area" of a site cut out of a larger model: `targets` (2, 2) xy min and max of what is planned for
    and scored; `imported` (k, 2) the convex polygon inside which every obstacle was imported (ENU metres)."""
    targets: np.ndarray
    imported: np.ndarray
    reach_m: float

    @staticmethod
    def from_doc(d: "Doc | None") -> "CutArea | None":
        if d is None:
            return None
        t = d.sub("targets")
        targets = np.array([t.vec("min", 2), t.vec("max", 2)])
        try:
            imported = np.asarray(d.list("imported"), float)
        except (TypeError, ValueError):
            imported = np.zeros((0, 2))
        if imported.ndim != 2 or imported.shape[1] != 2 or len(imported) < 3 or not np.isfinite(imported).all():
            raise InputError(f"{d.where}.imported: a polygon of at least 3 finite [x, y] points")
        if (targets[1] < targets[0]).any():
            raise InputError(f"{d.where}.targets: max below min")
        return CutArea(targets, imported, d.num("reach_m", 0.0))


@dataclass(frozen=True)
class SceneRecord:
    name: str
    origin: tuple[float, float, float] | None   # lat, lon (deg), height (m) of ENU (0, 0, 0); None: unknown
    ground_z: float
    gt_mesh: str | None           # relative to the scene folder; None in a planning-only scene (a proxy alone)
    gt_parts: tuple[str, ...]     # one textured OBJ per texture (the simulator's bodies)
    proxies: dict                 # kind -> relative mesh path
    raw: dict                     # the whole document (descriptive keys included)
    area: "CutArea | None" = None  # a --bbox cut: what is planned for, and where obstacles are known

    @staticmethod
    def from_dict(obj, where: str, folder: Path) -> "SceneRecord":
        d = Doc(obj, where)
        fmt = d.int("format", 1, optional=True) or 1
        if fmt > SCENE_FORMAT:
            raise InputError(f"{where}: format {fmt} is newer than this sgpg reads ({SCENE_FORMAT}); upgrade sgpg")
        o = d.sub("origin", optional=True)
        origin = None if o is None else (o.num("lat_deg", -90, 90), o.num("lon_deg", -180, 180), o.num("h_m"))
        gt = d.sub("gt", optional=True)
        mesh, parts = None, ()
        if gt is not None:
            mesh = gt.str("mesh")
            inside(folder, mesh, f"{where}.gt.mesh")
            parts = tuple(gt.list("parts"))
            for i, p in enumerate(parts):
                inside(folder, p, f"{where}.gt.parts[{i}]")
        proxies = {}
        for kind, entry in (d.dict("proxies", optional=True) or {}).items():
            rel = Doc(entry, f"{where}.proxies.{kind}").str("mesh")
            inside(folder, rel, f"{where}.proxies.{kind}.mesh")
            proxies[kind] = rel
        return SceneRecord(d.str("name", optional=True) or Path(folder).name, origin, d.num("ground_z", optional=True) or 0.0, mesh, parts, proxies, obj,
                           CutArea.from_doc(d.sub("area", optional=True)))

    @staticmethod
    def from_folder(folder: Path) -> "SceneRecord":
        folder = Path(folder)
        if folder.is_file() and folder.name == SceneFiles(folder.parent).scene_json.name:
            raise InputError(f"{folder} is the scene file; give its folder {folder.parent}")
        if not folder.is_dir():
            raise InputError(f"scene folder {folder} does not exist" if not folder.exists()
                             else f"{folder} is a file, not a scene folder")
        path = SceneFiles(folder).scene_json
        return SceneRecord.from_dict(read_json_file(path), str(path), folder)

    def proxy_path(self, folder: Path, kind: str) -> Path:
        if kind not in self.proxies:
            raise InputError(f"scene {folder} has no {kind} proxy (it has: {', '.join(self.proxies) or 'none'})")
        return inside(folder, self.proxies[kind], "proxy mesh")

    def gt_path(self, folder: Path) -> Path:
        if self.gt_mesh is None:
            raise InputError(f"scene {folder} has no ground truth (a planning-only scene): it cannot be flown or scored")
        return inside(folder, self.gt_mesh, "GT mesh")

    def part_paths(self, folder: Path) -> list[Path]:
        if not self.gt_parts:
            raise InputError(f"scene {folder} has no textured ground truth (a planning-only scene): it cannot be flown")
        return [inside(folder, p, "GT part") for p in self.gt_parts]

    def write(self, path: Path) -> None:
        # ten decimals: 1e-6 degrees (six) would put the origin, and every exported position, up to 11 cm off
        write_text_atomic(path, dumps(self.raw, ndigits=10))
