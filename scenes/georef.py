"""From the file's coordinates to the scene frame (docs/ARCHITECTURE.md, "Frames and units").

With a CRS (the file's own, or --crs): every vertex goes source CRS -> WGS84 latitude/longitude
(pyproj, the horizontal part of the CRS) -> local ENU, a tangent plane at the site's centre on the
ground (sgpg.mission.geodesy), so that grid scale and meridian convergence are taken out and headings
are from true north. Heights keep the file's vertical datum (no geoid model is applied): the
origin's height is recorded with the name of that datum.

Without a CRS the file is taken as a local metric frame: it is moved so that the ground lies at
z = 0 and its XY centre at the origin (the offset is recorded); a geodetic origin can be given with
--origin, else no mission files can be written for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sgpg.errors import InputError


@dataclass(frozen=True)
class Georef:
    crs: str | None                       # the source CRS as given, None for a local frame
    crs_name: str | None
    origin: tuple[float, float, float] | None   # lat, lon (deg), height (m) of ENU (0, 0, 0)
    height_ref: str                       # what the origin's height is measured from
    offset: np.ndarray                    # (3,) local frames: added to the (scaled) source coordinates

    def to_enu(self, pts: np.ndarray) -> np.ndarray:
        """(n, 3) scene-frame ENU of source points (n, 3) float64."""
        pts = np.asarray(pts, float)
        if self.crs is None:
            return pts + self.offset
        from sgpg.mission.geodesy import geodetic_to_enu

        lon, lat = _transformer(self.crs).transform(pts[:, 0], pts[:, 1])
        return geodetic_to_enu(np.c_[lat, lon, pts[:, 2]], self.origin)

    def describe(self) -> dict:
        if self.crs is None:
            return {"source_crs": None, "frame": "local (the file's own metric frame, moved by import_offset_m)"}
        return {"source_crs": self.crs, "source_crs_name": self.crs_name,
                "transform": "source CRS (horizontal part) -> WGS84 latitude/longitude (pyproj) -> topocentric "
                             "ENU at the origin; heights in the source vertical datum, no geoid applied",
                "height_reference": self.height_ref}


@lru_cache(maxsize=8)
def _transformer(crs: str):
    from pyproj import CRS, Transformer

    return Transformer.from_crs(CRS.from_user_input(crs).to_2d(), "EPSG:4326", always_xy=True)


def check_crs(text: str) -> tuple[str, str]:
    """(CRS as given, its name) of a projected CRS in metres; InputError otherwise."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        crs = CRS.from_user_input(text)
    except CRSError:
        raise InputError(f"unknown coordinate reference system {text!r} (give e.g. EPSG:2056 or EPSG:32632)") from None
    if crs.is_geocentric:
        raise InputError(f"{text} ({crs.name}) is geocentric (earth-centred X, Y, Z): its third coordinate is not a "
                         f"height; convert the file to a projected CRS first (e.g. its UTM zone)")
    horiz = crs.to_2d()
    if horiz.is_geographic:
        raise InputError(f"{text} ({crs.name}) is geographic (degrees): a mesh needs a projected CRS in metres, "
                         f"e.g. its UTM zone")
    unit = horiz.axis_info[0].unit_name if horiz.axis_info else "metre"
    if unit not in ("metre", "meter"):
        raise InputError(f"{text} ({crs.name}) measures in {unit}: only metre-based projected CRSs are supported")
    return text, crs.name


def vertical_datum(text: str) -> str:
    """amsl (a gravity-related height: the compound CRS's vertical part) or unknown, and its name."""
    from pyproj import CRS

    crs = CRS.from_user_input(text)
    if crs.is_compound and len(crs.sub_crs_list) > 1:
        return f"amsl: {crs.sub_crs_list[1].name} (the CRS's vertical datum)"
    return "unknown: the file's heights (the CRS declares no vertical datum)"


ORIGIN_HEIGHT_M = (-500.0, 9000.0)       # below the Dead Sea shore to above Everest: anything else is a wrong frame


def _check_origin(lat: float, lon: float, h: float, where: str) -> None:
    if not (np.isfinite(lat) and np.isfinite(lon)) or abs(lat) > 90:
        raise InputError(f"{where} gives no position on the earth (latitude {lat}, longitude {lon})")
    if not ORIGIN_HEIGHT_M[0] <= h <= ORIGIN_HEIGHT_M[1]:
        raise InputError(f"{where} puts the site's ground at {h:,.0f} m, outside {ORIGIN_HEIGHT_M[0]:,.0f} to "
                         f"{ORIGIN_HEIGHT_M[1]:,.0f} m: the heights are not in metres above a datum (a wrong CRS or units?)")


def _check_area_of_use(text: str, lat: float, lon: float, margin_deg: float = 0.5) -> None:
    """The site must lie inside the CRS's area of use (a little beyond is allowed: areas are rounded)."""
    from pyproj import CRS

    area = CRS.from_user_input(text).area_of_use
    if area is None:
        return
    inside = (area.south - margin_deg <= lat <= area.north + margin_deg
              and (area.west - margin_deg <= lon <= area.east + margin_deg or area.west > area.east))
    if not inside:
        raise InputError(f"the site's centre ({lat:.4f}, {lon:.4f}) lies outside the area of use of {text} "
                         f"({area.name}: latitude {area.south:g} to {area.north:g}, longitude {area.west:g} to "
                         f"{area.east:g}): wrong --crs, or coordinates of another grid")


def make_georef(crs: str | None, origin: tuple[float, float, float] | None, centre_xy: np.ndarray,
                ground_z: float, origin_height: str = "ellipsoidal") -> Georef:
    """The scene frame of a site whose source-coordinate XY centre is `centre_xy` and ground `ground_z`; a site
    outside its CRS's area of use, or at an impossible height, is refused in one line."""
    if crs is not None:
        if origin is not None:
            raise InputError("give --origin or a CRS (--crs, or the file's own), not both: with a CRS the "
                             "origin is the site's centre")
        text, name = check_crs(crs)
        lon, lat = _transformer(text).transform(float(centre_xy[0]), float(centre_xy[1]))
        _check_origin(float(lat), float(lon), float(ground_z), f"{text} at ({centre_xy[0]:.1f}, {centre_xy[1]:.1f})")
        _check_area_of_use(text, float(lat), float(lon))
        return Georef(text, name, (float(lat), float(lon), float(ground_z)), vertical_datum(text), np.zeros(3))
    if origin is not None:
        _check_origin(*map(float, origin), "--origin")
    offset = np.array([-centre_xy[0], -centre_xy[1], -ground_z], float)
    ref = f"{origin_height}: as given with --origin" if origin is not None else "unknown: no geodetic origin"
    return Georef(None, None, origin, ref, offset)
