"""Return to launch, the failsafe every client flies: climb to the return altitude where the vehicle is (or
keep its height if it is higher), fly straight home at that height, descend over the take-off spot
(PX4 Return mode, ArduPilot RTL, DJI return-to-home alike).

The return altitude of a file is the lowest that keeps the safety margin on that straight way home from
every point of the file's flight: the highest safety surface (the SDSM, obstacles plus the margin) under
any line from a point of the flight to home, plus one metre for the altimeter's error, rounded up to a
whole metre. It is written where each client takes it (`params` for the QGC files, DJI's globalRTHHeight)
and checked again by `sgpg check` on the files as written (`return_clearance`).
"""

from __future__ import annotations

import math

import numpy as np

from sgpg.errors import PlanningError
from sgpg.route.clearance import leg_samples, polyline_clearance

ALTIMETER_M = 1.0            # a barometer's or GNSS height's error over a sortie, on top of the margin
# the return altitudes each client takes, m above take-off: PX4 RTL_RETURN_ALT 0-150 m, ArduPilot RTL_ALT
# 0.3-3000 m (in cm), DJI return-to-home height 20-500 m (DJI Pilot 2)
CLIENT_RANGE = {"px4": (0.0, 150.0), "ardupilot": (0.3, 3000.0), "dji": (20.0, 500.0)}
# the failsafe settings the parameter files set: on a lost data link or RC link, return (PX4 NAV_*_ACT 2 is
# Return mode; ArduPilot FS_* 1 is RTL); ArduPilot's RTL_CONE_SLOPE 0 makes it climb to RTL_ALT near home too;
# its WP_YAW_BEHAVIOR 0 holds the heading along the legs (the default 2 faces the next waypoint), so that each
# photo stop turns from the previous stop's heading, as the stop was sized (sgpg.route.stops)
PARAMS = {"px4": (("RTL_TYPE", 0, 6), ("NAV_DLL_ACT", 2, 6), ("NAV_RCL_ACT", 2, 6)),
          "ardupilot": (("RTL_CONE_SLOPE", 0.0, 9), ("FS_GCS_ENABLE", 1, 2), ("FS_THR_ENABLE", 1, 2),
                        ("WP_YAW_BEHAVIOR", 0, 2))}


def _flight_samples(points: np.ndarray, step: float) -> np.ndarray:
    pts = np.asarray(points, float).reshape(-1, 3)
    return leg_samples(pts[:-1], pts[1:], step)[0] if len(pts) > 1 else pts


def required_height(points: np.ndarray, home: np.ndarray, sdsm, block: int = 256) -> float:
    """The highest safety surface (absolute z) under the straight lines from every point of a polyline (n, 3)
    to home's xy: what the return must fly above. Sampled every half cell along the flight and each line."""
    step = sdsm.cell_m / 2
    starts = _flight_samples(points, step)
    top = -np.inf
    for b0 in range(0, len(starts), block):
        p = starts[b0:b0 + block, :2]
        far = float(np.linalg.norm(p - home[:2], axis=1).max()) if len(p) else 0.0
        t = np.linspace(0.0, 1.0, max(2, int(math.ceil(far / step)) + 1))
        lines = p[:, None, :] + (home[None, None, :2] - p[:, None, :]) * t[None, :, None]
        top = max(top, float(sdsm.surface(lines.reshape(-1, 2)).max()))
    return top


def return_altitude(points: np.ndarray, home: np.ndarray, sdsm, ground_z: float) -> float:
    """The return altitude above the take-off spot (whole metres) that clears the way home from every point."""
    need = required_height(points, np.asarray(home, float), sdsm) + ALTIMETER_M - ground_z
    return float(math.ceil(max(need, float(np.asarray(home)[2]) - ground_z)))


def for_client(altitude: float, client: str, name: str) -> float:
    """The altitude as the client takes it (raised to its minimum), or PlanningError above its maximum."""
    lo, hi = CLIENT_RANGE[client]
    if altitude > hi:
        raise PlanningError(f"{name}: the return altitude must be {altitude:.0f} m above take-off to clear the site, "
                            f"above the {hi:.0f} m {client} takes; fly a smaller area per sortie or from another "
                            f"take-off point")
    return max(altitude, lo)


def params_text(firmware: str, altitude: float, note: str, yaw_rate_dps: float | None = None) -> str:
    """A QGroundControl parameter file (.params: vehicle, component, name, value, MAV_PARAM_TYPE) with the
    return altitude, the lost-link actions and, for PX4, the auto-mode yaw rate the photo stops were sized with
    (MPC_YAWRAUTO_MAX, 45 deg/s by default; ArduPilot's rate is in each CONDITION_YAW)."""
    rows = [("RTL_RETURN_ALT", float(altitude), 9)] if firmware == "px4" else [("RTL_ALT", int(round(altitude * 100)), 6)]
    rows += list(PARAMS[firmware])
    if firmware == "px4" and yaw_rate_dps is not None:
        rows.append(("MPC_YAWRAUTO_MAX", float(yaw_rate_dps), 9))
    lines = ["# Onboard parameters for Vehicle 1", f"# {note}", "#", "# Vehicle-Id Component-Id Name Value Type"]
    for name, value, kind in rows:
        text = f"{value:.6f}" if kind == 9 else str(int(value))
        lines.append(f"1\t1\t{name}\t{text}\t{kind}")
    return "\n".join(lines) + "\n"


def read_params(text: str) -> dict[str, float]:
    """name -> value of a .params file (comments and malformed lines skipped)."""
    out = {}
    for line in text.splitlines():
        parts = line.split("\t")
        if line.startswith("#") or len(parts) != 5:
            continue
        try:
            out[parts[2]] = float(parts[3])
        except ValueError:
            continue
    return out


def return_paths(points: np.ndarray, home: np.ndarray, altitude_abs: float, every_m: float = 5.0) -> list[np.ndarray]:
    """The ways home from points every `every_m` along a flown polyline: up to the return altitude (or at the
    point's own height if higher), straight across, down over home."""
    out = []
    for p in _flight_samples(points, every_m):
        z = max(float(p[2]), altitude_abs)
        out.append(np.array([p, [p[0], p[1], z], [home[0], home[1], z], home], float))
    return out


def return_clearance(points: np.ndarray, home: np.ndarray, altitude_abs: float, raycaster) -> tuple[float, list]:
    """The smallest distance to the mesh on any way home from the flight, and where."""
    worst, where = np.inf, []
    for path in return_paths(points, home, altitude_abs):
        d, at = polyline_clearance(raycaster, path)
        if d < worst:
            worst, where = d, np.round(at, 1).tolist()
    return float(worst), where


DJI_LOST_LINK = {"exitOnRCLost": "executeLostAction", "executeRCLostAction": "goBack"}
LOST_LINK = {"px4": {"NAV_DLL_ACT": 2, "NAV_RCL_ACT": 2}, "ardupilot": {"FS_GCS_ENABLE": 1, "FS_THR_ENABLE": 1}}


def written_return(path, row: dict) -> tuple[float | None, str | None]:
    """(the return altitude a written file makes the vehicle fly, what is wrong with its lost-link action or
    None) as the client would take them: a QGC file's .params, a KMZ's missionConfig. Litchi's CSV carries
    neither: the index's altitude is what the app must be set to."""
    import zipfile
    from pathlib import Path

    from lxml import etree

    from sgpg.mission.readback import wpml_namespaces

    path = Path(path)
    if path.suffix == ".plan":
        fw = "px4" if "px4" in row.get("client", "") else "ardupilot"
        params_file = path.with_name(row.get("params") or path.stem + ".params")
        if not params_file.is_file():
            return None, f"{params_file.name} is missing: the vehicle keeps its own return altitude"
        p = read_params(params_file.read_text())
        alt = p.get("RTL_RETURN_ALT") if fw == "px4" else (p["RTL_ALT"] / 100 if "RTL_ALT" in p else None)
        wrong = [f"{k} {p.get(k)!r} (return is {v})" for k, v in LOST_LINK[fw].items() if p.get(k) != v]
        return alt, ("; ".join(wrong) or None)
    if path.suffix == ".kmz":
        with zipfile.ZipFile(path) as z:
            root = etree.fromstring(z.read("wpmz/waylines.wpml"))
        ns = wpml_namespaces(root)
        get = lambda k: root.findtext(f".//wpml:missionConfig/wpml:{k}", namespaces=ns)  # noqa: E731
        wrong = [f"{k} {get(k)!r} (return is {v!r})" for k, v in DJI_LOST_LINK.items() if get(k) != v]
        alt = get("globalRTHHeight")
        return (float(alt) if alt else None), ("; ".join(wrong) or None)
    return row.get("return_altitude_m"), None
