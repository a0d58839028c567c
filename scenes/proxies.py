"""The three proxies of the paper (section 4): 2.5D box, 2.5D coarse and 3D inter.

- `box`: per object of the 2.5D set, its minimum rotated bounding rectangle extruded from the
  ground to the object's highest point;
- `coarse`: the object's footprint (holes kept) extruded to its main roof height: no trees, no
  rooftop details, overhangs filled down to the ground;
- `inter`: the GT simplified by quadric decimation, trees replaced by coarse blobs.
Each proxy has a ground plane over the scene bounds with the proxy's own footprints cut out, and
closed solids (bottom faces included) so that other tools can treat them as watertight.
"""

from __future__ import annotations

import logging

import numpy as np
import shapely
import trimesh
from shapely.geometry import Polygon

from scenes import geometry as geo
from scenes.model import SceneObject, SceneSpec, _polygons, ground_pieces

log = logging.getLogger(__name__)

PROXY_KINDS = ("box", "coarse", "inter")


def _ground_with_holes(bounds, holes: list[Polygon]) -> trimesh.Trimesh:
    ground = shapely.geometry.box(*bounds)
    if holes:
        ground = ground.difference(shapely.union_all(holes))
    return trimesh.util.concatenate([geo.cap(p, 0.0) for p in _polygons(ground)])


def _clean(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces(height=1e-6))
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    return mesh


def box_proxy(bounds, objects: list[SceneObject]) -> trimesh.Trimesh:
    rects = [o.footprint.minimum_rotated_rectangle for o in objects if o.in_2p5d]
    solids = [geo.prism(r, 0.0, o.z_max, bottom=True) for r, o in zip(rects, [o for o in objects if o.in_2p5d])]
    return _clean(trimesh.util.concatenate(solids + [_ground_with_holes(bounds, rects)]))


def coarse_proxy(bounds, objects: list[SceneObject]) -> trimesh.Trimesh:
    chosen = [o for o in objects if o.in_2p5d]
    solids = [geo.prism(poly, 0.0, o.roof_z, bottom=True) for o in chosen for poly in _polygons(o.footprint)]
    return _clean(trimesh.util.concatenate(solids + [_ground_with_holes(bounds, [o.footprint for o in chosen])]))


def decimate(mesh: trimesh.Trimesh, target_faces: int) -> trimesh.Trimesh:
    """Quadric edge-collapse decimation (open3d) to about `target_faces`, boundaries preserved."""
    import open3d as o3d

    if len(mesh.faces) <= target_faces:
        return mesh
    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(mesh.vertices),
                                  o3d.utility.Vector3iVector(mesh.faces))
    m = m.simplify_quadric_decimation(target_number_of_triangles=int(target_faces), boundary_weight=1e3)
    m.remove_degenerate_triangles()
    m.remove_duplicated_triangles()
    m.remove_unreferenced_vertices()
    return trimesh.Trimesh(np.asarray(m.vertices), np.asarray(m.triangles), process=False)


def inter_proxy(spec: SceneSpec, ratio: float = 0.25, min_faces: int = 64) -> trimesh.Trimesh:
    """3D simplified GT: finely tessellated parts (domes, tanks) decimated to `ratio` of their faces,
    planar parts kept as they are (they are already minimal), trees as blobs, ground kept."""
    solids = []
    for o in spec.objects:
        if o.blob is not None:
            solids.append(o.blob)
            continue
        for m, _ in o.parts:
            m = _clean(m.copy())
            if len(m.faces) > min_faces:
                m = decimate(m, max(min_faces // 2, int(len(m.faces) * ratio)))
            solids.append(m)
    ground = [m for m, _ in ground_pieces(spec)]
    return _clean(trimesh.util.concatenate(solids + ground))


INTER_TOLERANCE_M = 0.25          # a derived inter stays within this of the GT's top surface
INTER_RATIOS = (0.25, 0.5, 1.0)    # decimation ratios tried in turn (1.0: the GT itself, cleaned)


def checked_inter(spec: SceneSpec, gt: list[trimesh.Trimesh]) -> tuple[trimesh.Trimesh, dict]:
    """The inter proxy of an imported site: decimated as little as needed to stay within
    INTER_TOLERANCE_M of the GT's top surface (decimation can collapse thin or small parts)."""
    from scenes.deficit import proxy_deficit

    for ratio in INTER_RATIOS:
        mesh = inter_proxy(spec, ratio=ratio, min_faces=64 if ratio < 1.0 else 10 ** 9)
        d = proxy_deficit(gt, mesh)
        if d["max_m"] <= INTER_TOLERANCE_M:
            break
        log.info("inter proxy at decimation ratio %.2f is %.2f m below the GT: less decimation", ratio, d["max_m"])
    return mesh, d | {"decimation_ratio": ratio}


def build_proxies(spec: SceneSpec, gt: list[trimesh.Trimesh] | None = None) -> tuple[dict, dict]:
    """The three proxies and their deficits against the GT meshes `gt` (scenes.deficit)."""
    from scenes.deficit import deficit_by_kind

    imported = any(o.kind == "imported" for o in spec.objects)
    proxies = {"box": box_proxy(spec.bounds, spec.objects), "coarse": coarse_proxy(spec.bounds, spec.objects)}
    deficits = {}
    if imported and gt:
        proxies["inter"], deficits["inter"] = checked_inter(spec, gt)
    else:
        proxies["inter"] = inter_proxy(spec)
    for k, m in proxies.items():
        if gt:
            deficits[k] = deficit_by_kind(gt, m) | {kk: v for kk, v in deficits.get(k, {}).items()
                                                    if kk == "decimation_ratio"}
        log.info("proxy %s: %d faces", k, len(m.faces))
    return proxies, deficits
