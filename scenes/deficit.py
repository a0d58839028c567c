"""How far the ground truth rises above a proxy: the number that says how much a plan made on the
proxy can trust it.

Both surfaces are rasterised the way the SDSM is (sgpg.site.rasterise: the highest point of each cell),
on CELL_M cells; the footprint is the set of cells where the GT stands more than FOOTPRINT_M above
the ground. The deficit of a cell is the GT's top minus the proxy's top (never negative); reported
are the worst cell and the share of the footprint where it exceeds 1 m.
"""

from __future__ import annotations

import numpy as np
import trimesh

from sgpg.site.rasterise import max_height_grid

CELL_M = 0.5
FOOTPRINT_M = 0.5


def _grid(meshes: list[trimesh.Trimesh], origin, shape, floor: float) -> np.ndarray:
    tris = np.concatenate([np.asarray(m.triangles) for m in meshes if len(m.faces)])
    return max_height_grid(tris, origin, CELL_M, shape, floor)


def proxy_deficit(gt: list[trimesh.Trimesh], proxy: trimesh.Trimesh, ground_z: float = 0.0) -> dict:
    """{"max_m", "share_above_1m", "footprint_m2", "cell_m"} of a proxy against GT meshes (world ENU)."""
    lo = np.min([m.bounds[0, :2] for m in gt], axis=0) - CELL_M
    hi = np.max([m.bounds[1, :2] for m in gt], axis=0) + CELL_M
    shape = tuple(np.ceil((hi - lo) / CELL_M).astype(int)[::-1])
    g = _grid(gt, lo, shape, ground_z)
    p = _grid([proxy], lo, shape, ground_z)
    foot = g > ground_z + FOOTPRINT_M
    d = np.maximum(g - p, 0.0)[foot]
    return {"max_m": float(d.max()) if len(d) else 0.0, "share_above_1m": float((d > 1.0).mean()) if len(d) else 0.0,
            "footprint_m2": float(foot.sum() * CELL_M ** 2), "cell_m": CELL_M}


def deficit_by_kind(gt: list[trimesh.Trimesh], proxy: trimesh.Trimesh, ground_z: float = 0.0) -> dict:
    """proxy_deficit of the whole GT, with `by_kind` {kind: deficit} for each kind of obstacle (mesh.metadata
    "kind": building, bridge, vegetation, other, structure; the ground is no obstacle) and `worst_kind`."""
    out = proxy_deficit(gt, proxy, ground_z)
    kinds: dict[str, list] = {}
    for m in gt:
        kinds.setdefault(m.metadata.get("kind", "structure"), []).append(m)
    kinds.pop("ground", None)
    out["by_kind"] = {k: proxy_deficit(ms, proxy, ground_z) for k, ms in sorted(kinds.items())
                      if any(len(m.faces) for m in ms)}
    worst = max(out["by_kind"].items(), key=lambda kv: kv[1]["max_m"], default=(None, None))[0]
    out["worst_kind"] = worst if worst is not None and out["by_kind"][worst]["max_m"] > 0 else None
    return out


def describe(kind: str, d: dict) -> str:
    from sgpg.site.proxy import deficit_cause

    return (f"{kind} up to {d['max_m']:.2f} m below the GT{deficit_cause(d)} ({100 * d['share_above_1m']:.1f}% of the "
            f"footprint by > 1 m)")
