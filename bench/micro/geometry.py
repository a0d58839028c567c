"""Planner geometry speed: segmentation + primitives on a ~100k-face proxy, SDSM of 225,000 m^2 at 1 m.

Targets (issue 3): each under 5 s on 2 cores. The 100k-face proxy is the campus GT geometry
(buildings plus icosphere trees), i.e. as detailed as an oblique-photogrammetry mesh.
"""

from __future__ import annotations

import trimesh

from bench.common import repeat, write, yes
from scenes.build import gt_meshes
from scenes.catalog import get_spec
from sgpg.geometry.raycast import Raycaster
from sgpg.primitives.extract import extract_primitives
from sgpg.primitives.segment import segment
from sgpg.site.sdsm import build_sdsm


def campus_mesh(area: float) -> trimesh.Trimesh:
    spec = get_spec("campus", 0, area_m2=area)
    m = trimesh.util.concatenate([mesh for mesh, _ in gt_meshes(spec)])
    m.merge_vertices()
    return m


def main() -> None:
    mesh = campus_mesh(225_000.0)
    seg_time, seg = repeat(lambda: segment(mesh, ground_z=0.0))
    prim_time, prims = repeat(lambda: extract_primitives(seg))
    rc = Raycaster(mesh)
    sdsm_time, sdsm = repeat(lambda: build_sdsm(mesh, ground_z=0.0, raycaster=rc))
    total = seg_time["median_s"] + prim_time["median_s"]
    write("geometry", {
        "proxy_faces": len(mesh.faces),
        "regions": seg.n_regions, "primitives": prims.counts(),
        "segment": seg_time, "primitives_time": prim_time,
        "segment_plus_primitives_median_s": total, "target_segment_plus_primitives_s": 5.0,
        "sdsm_cells": int(sdsm.height.size), "sdsm_area_m2": float(sdsm.height.size * sdsm.cell_m ** 2),
        "sdsm": sdsm_time, "target_sdsm_s": 5.0,
        "met": {"segment_plus_primitives": total < 5.0, "sdsm": sdsm_time["median_s"] < 5.0},
    })


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    """This benchmark's rows of the results table (benchmark, measure, target, measured, met), from its stored
    results; load(name): a result of bench/results or None."""
    out = []
    g = load("geometry")
    if g:
        out.append(("geometry", f"segmentation + primitives, {g['proxy_faces']:,}-face proxy", "< 5 s",
                    f"{g['segment_plus_primitives_median_s']:.2f} s", yes(g["met"]["segment_plus_primitives"])))
        out.append(("geometry", f"SDSM of {g['sdsm_area_m2']:,.0f} m^2 at 1 m", "< 5 s", f"{g['sdsm']['median_s']:.3f} s",
                    yes(g["met"]["sdsm"])))
    return out


if __name__ == "__main__":
    main()
