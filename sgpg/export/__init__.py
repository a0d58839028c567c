"""Mission files a drone can fly: QGroundControl .plan, DJI WPML .kmz, Litchi CSV, GeoJSON."""

from __future__ import annotations

from pathlib import Path

from sgpg.export.geojson import write_geojson
from sgpg.export.litchi import write_litchi
from sgpg.export.qgc import write_qgc
from sgpg.export.waypoints import flight_items
from sgpg.export.wpml import write_wpml


def export_plan(plan: dict, scene_meta: dict, out: Path, speed: float = 5.0, hold_s: float = 2.0) -> dict:
    """Write every mission format for plan.json `plan` into folder `out`; returns the file names."""
    o = scene_meta["origin"]
    origin = (float(o["lat_deg"]), float(o["lon_deg"]), float(o["h_m"]))
    items, take_off = flight_items(plan, origin, float(scene_meta.get("ground_z", 0.0)))
    out = Path(out)
    write_qgc(items, take_off, out / "mission.plan", speed, hold_s)
    write_wpml(items, out / "mission.kmz", speed)
    csvs = write_litchi(items, out, speed)
    write_geojson(items, take_off, out / "mission.geojson", plan)
    return {"qgc": "mission.plan", "wpml": "mission.kmz", "litchi": [p.name for p in csvs], "geojson": "mission.geojson"}


def export_all(result, scene_meta: dict, out: Path) -> dict:
    uav = result.plan["config"]["uav"]
    return export_plan(result.plan, scene_meta, out, speed=uav["cruise_speed_ms"], hold_s=uav["settle_shoot_s"])
