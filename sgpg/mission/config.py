"""The mission files' options: height reference, per-client limits, DJI aircraft. (A photo stop's waits are
the plan's vehicle's: sgpg.route.energy.UAVParams.settle_s, shoot_s.)"""

from __future__ import annotations

from dataclasses import dataclass

from sgpg.errors import InputError
from sgpg.options import opt

ALTITUDE_REFS = ("takeoff", "ellipsoid", "amsl")
DJI_AIRCRAFT = ("m300", "m350", "m3e")


@dataclass(frozen=True)
class MissionConfig:
    altitude_ref: str = opt("takeoff", "heights in the mission files: takeoff (above the take-off point), ellipsoid "
                            "(WGS84, QGC has no such frame), amsl (above mean sea level; needs a geoid model)",
                            flag="altitude-ref", choices=ALTITUDE_REFS)
    geoid_grid: str = opt("us_nga_egm96_15.tif", "PROJ grid of geoid heights above WGS84 used for amsl (EGM96, "
                          "DJI's height model); a file name in PROJ's data folder or a path", flag="geoid-grid")
    litchi_max_waypoints: int = opt(99, "most waypoints per Litchi mission file")
    wpml_max_waypoints: int = opt(65535, "most waypoints per DJI WPML wayline (the spec's index range)")
    qgc_max_items: int = opt(500, "most MAVLink mission items per QGC file (PX4 stores 500 on NuttX boards)")
    dji_aircraft: str = opt("m300", "DJI aircraft and camera of the WPML files: m300 (M300 RTK + Zenmuse P1), m350 "
                            "(M350 RTK + P1), m3e (Mavic 3 Enterprise)", flag="dji-aircraft", choices=DJI_AIRCRAFT)

    def __post_init__(self):
        if self.altitude_ref not in ALTITUDE_REFS:
            raise InputError(f"unknown altitude reference {self.altitude_ref!r}; choose one of {', '.join(ALTITUDE_REFS)}")
        if self.dji_aircraft not in DJI_AIRCRAFT:
            raise InputError(f"unknown DJI aircraft {self.dji_aircraft!r}; choose one of {', '.join(DJI_AIRCRAFT)}")
        for name in ("litchi_max_waypoints", "wpml_max_waypoints", "qgc_max_items"):
            if getattr(self, name) < 2:
                raise InputError(f"{name} must be at least 2 (a mission needs two waypoints), got {getattr(self, name)}")
