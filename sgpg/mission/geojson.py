"""GeoJSON (RFC 7946): one LineString feature per sortie (its whole flight, hover point to hover
point) and one Point per viewpoint, positions [longitude, latitude, height]. RFC 7946 puts heights
on the WGS84 ellipsoid; when the scene's origin height is not ellipsoidal and no geoid model is
installed, the heights are the origin's datum and the foreign member `height_reference` says so."""

from __future__ import annotations

import json
from pathlib import Path

from sgpg.contract.records import write_text_atomic
from sgpg.mission.waypoints import Waypoints


def _coords(w) -> list[float]:
    h = w.ellipsoidal if w.ellipsoidal is not None else w.rel + 0.0
    return [round(w.lon, 9), round(w.lat, 9), round(h, 3)]


def write_geojson(sorties: list[Waypoints], path: Path, primitive: dict[int, str], origin_datum: str) -> None:
    feats = []
    ellipsoidal = all(w.ellipsoidal is not None for s in sorties for w in s.points)
    for k, wps in enumerate(sorties):
        for order, w in enumerate(wps.points):
            if w.photo:
                feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": _coords(w)},
                              "properties": {"viewpoint_id": w.viewpoint_id, "sortie": k + 1, "order": order,
                                             "yaw_deg": round(w.yaw_deg, 3), "pitch_deg": round(w.pitch_deg, 3),
                                             "rel_alt_m": round(w.rel, 3), "primitive": primitive.get(w.viewpoint_id, "")}})
        feats.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": [_coords(w) for w in wps.points]},
                      "properties": {"name": f"sortie {k + 1}", "sortie": k + 1, "n_points": len(wps),
                                     "n_photos": wps.photos}})
    doc = {"type": "FeatureCollection", "features": feats,
           "height_reference": "WGS84 ellipsoid (RFC 7946)" if ellipsoidal else
           f"above the take-off point (the scene's origin height is {origin_datum} and no geoid model is installed)"}
    write_text_atomic(path, json.dumps(doc, indent=1))
