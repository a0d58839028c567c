"""Bounded work: requests whose size estimate is far beyond any real site are refused before the
work starts, with the estimate in the message (`--force` accepts them).

The estimates are cheap upper bounds: targets from the proxy's area over the area one target
stands for at the asked GSD and overlap (the sampling's grid spacing), grid cells from the
proxy's XY extent over the SDSM cell.
"""

from __future__ import annotations

import numpy as np
import trimesh

from sgpg.constants import MAX_GRID_CELLS, MAX_OVERLAP, MAX_TARGETS
from sgpg.errors import InputError
from sgpg.geometry.camera import Camera


def estimate_targets(area_m2: float, camera: Camera, gsd_m: float, forward: float, side: float) -> int:
    sf, ss = camera.spacing(gsd_m, forward, side)
    return int(area_m2 / max(sf * ss, 1e-12))


def grid_cells(extent_xy: np.ndarray, cell_m: float) -> int:
    nx, ny = (np.asarray(extent_xy, float) / cell_m + 1).astype(np.int64)
    return int(nx * ny)


def check_grid(extent_xy: np.ndarray, cell_m: float, what: str, force: bool, override: str = "--force") -> None:
    n = grid_cells(extent_xy, cell_m)
    if n > MAX_GRID_CELLS and not force:
        ex, ey = extent_xy
        raise InputError(f"{what}: {ex:,.0f} x {ey:,.0f} m at {cell_m:g} m cells is {n:,} cells (limit {MAX_GRID_CELLS:,}); "
                         f"wrong units? (pass --units, or {override} to go on)")


def check_plan_request(mesh: trimesh.Trimesh, camera: Camera, geometry, force: bool = False) -> None:
    """Refuse an overlap above MAX_OVERLAP and plans whose estimated size exceeds the limits."""
    worst = max(geometry.forward, geometry.side)
    if worst > MAX_OVERLAP and not force:
        raise InputError(f"overlap {worst:.3g} is above {MAX_OVERLAP}: the targets grow as 1 / (1 - overlap)^2 "
                         f"(pass --force to plan it anyway)")
    n = estimate_targets(float(mesh.area), camera, geometry.gsd_m, geometry.forward, geometry.side)
    if n > MAX_TARGETS and not force:
        raise InputError(f"about {n:,} targets at GSD {geometry.gsd_m:g} m/px and overlap {geometry.forward:g}/"
                         f"{geometry.side:g} on {mesh.area:,.0f} m^2 of proxy (limit {MAX_TARGETS:,}); raise the GSD "
                         f"or lower the overlap (or pass --force)")
    check_grid(np.ptp(mesh.vertices[:, :2], axis=0), geometry.sdsm.cell_m, "the SDSM", force)
