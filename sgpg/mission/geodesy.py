"""Local ENU <-> WGS84 through pyproj (topocentric conversion about the scene's geodetic origin)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=16)
def _pipeline(lat: float, lon: float, h: float, inverse: bool):
    from pyproj import Transformer

    p = (f"+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84 "
         f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat!r} +lon_0={lon!r} +h_0={h!r}")
    t = Transformer.from_pipeline(p)
    return t


def enu_to_geodetic(enu: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """(n, 3) [lat deg, lon deg, ellipsoidal h m] of local ENU points (n, 3)."""
    from pyproj.enums import TransformDirection

    enu = np.atleast_2d(np.asarray(enu, float))
    t = _pipeline(*origin, False)
    lon, lat, h = t.transform(enu[:, 0], enu[:, 1], enu[:, 2], direction=TransformDirection.INVERSE)
    return np.c_[lat, lon, h]


def geodetic_to_enu(llh: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """(n, 3) local ENU of [lat, lon, h] points (n, 3)."""
    llh = np.atleast_2d(np.asarray(llh, float))
    t = _pipeline(*origin, False)
    e, n, u = t.transform(llh[:, 1], llh[:, 0], llh[:, 2])
    return np.c_[e, n, u]
