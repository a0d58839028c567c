"""Heights in the mission files: above the take-off point, WGS84 ellipsoidal, or above mean sea level.

The scene's origin has a height and says what it is measured from (scene.json origin.height_reference:
ellipsoidal, amsl, or unknown). Heights above take-off need nothing more; the other two need the
origin's own reference or a geoid model to go between them (N, the geoid's height above the
ellipsoid: h = H + N). The geoid is a PROJ vertical grid (EGM96 by default, the model DJI's EGM96
height mode names); without it those references are refused before any planning is done.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np

from sgpg.errors import InputError


def origin_datum(scene) -> str:
    """ellipsoidal | amsl | unknown: what the scene origin's height is measured from."""
    o = (scene.raw.get("origin") or {}) if scene.origin is not None else {}
    ref = str(o.get("height_reference", "unknown")).lower()
    for name in ("ellipsoidal", "amsl"):
        if ref.startswith(name):
            return name
    return "unknown"


@lru_cache(maxsize=4)
def _geoid_transformer(grid: str):
    from pyproj import Transformer
    from pyproj.exceptions import ProjError

    name = str(Path(grid).resolve()) if Path(grid).exists() else grid
    try:
        return Transformer.from_pipeline(f"+proj=vgridshift +grids={name} +multiplier=1")
    except ProjError:
        raise InputError(f"no geoid model: the PROJ grid {grid!r} is not installed (get it with `projsync --file "
                         f"{grid}` or give a grid file with --geoid-grid PATH); heights above sea level need it") from None


def geoid_height(grid: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """N(lat, lon) in metres from a PROJ vertical grid; InputError if the grid is missing."""
    t = _geoid_transformer(grid)

    def n(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        lat, lon = np.atleast_1d(np.asarray(lat, float)), np.atleast_1d(np.asarray(lon, float))
        _, _, z = t.transform(lon, lat, np.zeros_like(lat))
        z = np.asarray(z, float)
        if not np.isfinite(z).all():
            raise InputError(f"the geoid grid {grid!r} does not cover latitude {lat[0]:.5f}, longitude {lon[0]:.5f}")
        return z
    return n


@dataclass(frozen=True)
class Heights:
    """Every height a client may want for points given as [lat, lon, h] in the origin's datum."""
    ref: str                                   # the asked reference: takeoff | ellipsoid | amsl
    takeoff_h: float                           # the take-off point's height in the origin's datum
    datum: str                                 # the origin's: ellipsoidal | amsl | unknown
    geoid: Callable | None                     # N(lat, lon), when a geoid grid is installed

    def relative(self, llh: np.ndarray) -> np.ndarray:
        return llh[:, 2] - self.takeoff_h

    def ellipsoidal(self, llh: np.ndarray) -> np.ndarray | None:
        if self.datum == "ellipsoidal":
            return llh[:, 2]
        if self.datum == "amsl" and self.geoid is not None:
            return llh[:, 2] + self.geoid(llh[:, 0], llh[:, 1])
        return None

    def amsl(self, llh: np.ndarray) -> np.ndarray | None:
        if self.datum == "amsl":
            return llh[:, 2]
        if self.datum == "ellipsoidal" and self.geoid is not None:
            return llh[:, 2] - self.geoid(llh[:, 0], llh[:, 1])
        return None


def resolve_heights(ref: str, scene, takeoff_h: float, geoid_grid: str) -> Heights:
    """The heights the exporters need for `ref`; InputError (one line) when they cannot be had."""
    datum = origin_datum(scene)
    if ref == "takeoff":
        geoid = _optional_geoid(geoid_grid)
        return Heights(ref, takeoff_h, datum, geoid)
    if datum == "unknown":
        raise InputError(f"--altitude-ref {ref}: the scene's origin height has no known reference "
                         f"({scene.raw.get('origin', {}).get('height_reference', 'none')}); use --altitude-ref takeoff")
    need_geoid = ref == "amsl" or datum != "ellipsoidal"
    geoid = geoid_height(geoid_grid) if need_geoid else _optional_geoid(geoid_grid)
    if need_geoid:
        geoid(np.array([scene.origin[0]]), np.array([scene.origin[1]]))     # covers the site
    return Heights(ref, takeoff_h, datum, geoid)


def _optional_geoid(grid: str):
    try:
        return geoid_height(grid)
    except InputError:
        return None
