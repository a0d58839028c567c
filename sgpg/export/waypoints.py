"""The flight as a list of mission items (shared by every exporter)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgpg.export.geodesy import enu_to_geodetic


@dataclass(frozen=True)
class Item:
    enu: np.ndarray          # (3,) local ENU
    lat: float
    lon: float
    h: float                 # ellipsoidal height
    rel_alt: float           # height above the take-off ground
    yaw_deg: float           # heading, clockwise from north, (-180, 180]
    pitch_deg: float         # gimbal pitch, 0 level, -90 down
    photo: bool              # a photographic stop (else a pass-through detour point)
    viewpoint_id: int        # -1 for detour points


def flight_sequence(home, viewpoints: list[dict], route: list[int], legs: list) -> dict:
    """The whole flight in order: take-off hover point, each leg's detour points, each viewpoint, the
    return leg, the take-off point again. Returns arrays: points (n, 3), yaw_deg, pitch_deg (detour
    points keep the previous heading), photo (bool), viewpoint_id (-1 for home and detour points)."""
    vps = {v["id"]: v for v in viewpoints}
    pts, yaw, pitch, photo, vid = [np.asarray(home, float)], [0.0], [0.0], [False], [-1]
    cur_y, cur_p = 0.0, 0.0
    stops = [vps[i] for i in route] + [None]
    for k, v in enumerate(stops):
        for p in (legs[k] if k < len(legs) else []):
            pts.append(np.asarray(p, float)), yaw.append(cur_y), pitch.append(cur_p), photo.append(False), vid.append(-1)
        if v is None:
            pts.append(np.asarray(home, float)), yaw.append(cur_y), pitch.append(cur_p), photo.append(False), vid.append(-1)
        else:
            cur_y, cur_p = float(v["yaw_deg"]), float(v["pitch_deg"])
            pts.append(np.asarray(v["position"], float)), yaw.append(cur_y), pitch.append(cur_p), photo.append(True)
            vid.append(int(v["id"]))
    return {"points": np.array(pts).reshape(-1, 3), "yaw_deg": np.array(yaw), "pitch_deg": np.array(pitch),
            "photo": np.array(photo), "viewpoint_id": np.array(vid)}


def flight_items(plan: dict, origin: tuple[float, float, float], ground_z: float = 0.0) -> tuple[list[Item], np.ndarray]:
    """Mission items from the first leg to the return leg (the take-off hover point itself, first and
    last, is left to the autopilot's take-off and return-to-launch), and the take-off point [lat, lon, h]."""
    seq = flight_sequence(plan["home"], plan["viewpoints"], plan["route"], plan["legs"])
    sel = slice(1, len(seq["points"]) - 1)
    enu = seq["points"][sel]
    llh = enu_to_geodetic(enu, origin) if len(enu) else np.zeros((0, 3))
    home = np.asarray(plan["home"], float)
    take_off = enu_to_geodetic(np.array([[home[0], home[1], ground_z]]), origin)[0]
    yaw, pitch, photo, vid = (seq[k][sel] for k in ("yaw_deg", "pitch_deg", "photo", "viewpoint_id"))
    items = [Item(enu[i], float(llh[i, 0]), float(llh[i, 1]), float(llh[i, 2]), float(enu[i, 2] - ground_z),
                  float(yaw[i]), float(pitch[i]), bool(photo[i]), int(vid[i])) for i in range(len(enu))]
    return items, take_off
