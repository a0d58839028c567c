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


def flight_items(plan: dict, origin: tuple[float, float, float], ground_z: float = 0.0) -> tuple[list[Item], np.ndarray]:
    """Items in flight order from take-off hover point to the last viewpoint (the return leg's detour
    points included), and the take-off point [lat, lon, h]. Detour points keep the previous heading."""
    vps = {v["id"]: v for v in plan["viewpoints"]}
    home = np.asarray(plan["home"], float)
    enu, yaw, pitch, photo, vid = [], [], [], [], []
    cur_yaw, cur_pitch = 0.0, 0.0
    for k, v_id in enumerate(plan["route"]):
        for p in plan["legs"][k]:
            enu.append(p), yaw.append(cur_yaw), pitch.append(cur_pitch), photo.append(False), vid.append(-1)
        v = vps[v_id]
        cur_yaw, cur_pitch = v["yaw_deg"], v["pitch_deg"]
        enu.append(v["position"]), yaw.append(cur_yaw), pitch.append(cur_pitch), photo.append(True), vid.append(v_id)
    for p in plan["legs"][len(plan["route"])] if len(plan["legs"]) > len(plan["route"]) else []:
        enu.append(p), yaw.append(cur_yaw), pitch.append(cur_pitch), photo.append(False), vid.append(-1)
    enu = np.asarray(enu, float).reshape(-1, 3)
    llh = enu_to_geodetic(enu, origin) if len(enu) else np.zeros((0, 3))
    take_off = enu_to_geodetic(np.array([[home[0], home[1], ground_z]]), origin)[0]
    items = [Item(enu[i], float(llh[i, 0]), float(llh[i, 1]), float(llh[i, 2]), float(enu[i, 2] - ground_z),
                  float(yaw[i]), float(pitch[i]), bool(photo[i]), int(vid[i])) for i in range(len(enu))]
    return items, take_off
