"""UV charts, texture atlases and textured OBJ output for ground-truth meshes.

Charts: faces grouped by their dominant normal axis (+-x, +-y, +-z) and split into connected
components, each projected on the plane of its axis. For the prisms, roofs and blobs of procedural
scenes this projection is injective within a chart and stretches slopes by at most 1/cos(45 deg).
Charts are shelf-packed into square atlases; each atlas is written as its own OBJ + MTL + PNG because
pybullet shows only the first texture of a multi-material OBJ (docs/ARCHITECTURE.md, "The simulator"). A combined `gt_mesh.obj`
references all atlases for other tools.
"""

from __future__ import annotations

import io
import logging
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import scipy.sparse
import scipy.sparse.csgraph
import trimesh

from scenes.texture import Material, module_tile, paint, value_noise

log = logging.getLogger(__name__)

_AXES = {0: (1, 2), 1: (0, 2), 2: (0, 1)}   # projection axes per dominant normal axis; walls keep z as v
PAD = 2                                      # texels of padding around each chart (bilinear filtering)


@dataclass
class Chart:
    vertices: np.ndarray      # (k, 3) float, world ENU
    faces: np.ndarray         # (m, 3) int into vertices
    uv_m: np.ndarray          # (k, 2) float, chart coordinates in metres
    material: Material
    vertical: bool
    texel_m: float
    size_px: tuple[int, int] = (0, 0)     # (w, h) including padding
    axis: int = 2                         # the dominant normal axis the chart is projected along
    atlas: int = -1
    origin_px: tuple[int, int] = (0, 0)   # (x, y) of the top-left corner in the atlas


def _chart_labels(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Per-face chart label and per-face dominant axis group (axis * 2 + negative)."""
    normals = mesh.face_normals
    axis = np.abs(normals).argmax(axis=1)
    group = axis * 2 + (normals[np.arange(len(normals)), axis] < 0)
    merged = mesh.copy()
    merged.merge_vertices()
    adj = merged.face_adjacency
    same = group[adj[:, 0]] == group[adj[:, 1]]
    adj = adj[same]
    n = len(mesh.faces)
    graph = scipy.sparse.coo_matrix((np.ones(len(adj)), (adj[:, 0], adj[:, 1])), shape=(n, n))
    _, labels = scipy.sparse.csgraph.connected_components(graph, directed=False)
    return labels, group


def make_charts(mesh: trimesh.Trimesh, material: Material, max_px: int) -> list[Chart]:
    """Split one mesh into charts with planar projections, sized for an atlas of `max_px` texels."""
    labels, group = _chart_labels(mesh)
    charts = []
    for label in np.unique(labels):
        fidx = np.flatnonzero(labels == label)
        axis = int(group[fidx[0]] // 2)
        used, inverse = np.unique(mesh.faces[fidx], return_inverse=True)
        verts = mesh.vertices[used]
        uv = verts[:, list(_AXES[axis])]
        extent = np.ptp(uv, axis=0)
        texel = material.texel_m
        # A chart larger than the atlas gets coarser texels rather than a second atlas page.
        texel = max(texel, float(extent.max()) / (max_px - 2 * PAD - 2))   # ceil(e / texel) + 1 + 2 PAD <= max_px
        size = tuple(int(np.ceil(e / texel)) + 1 + 2 * PAD for e in extent)
        charts.append(Chart(verts, inverse.reshape(-1, 3), uv, material, axis != 2, texel, size, axis))
    return charts


def pack(charts: list[Chart], atlas_px: int) -> int:
    """Shelf-pack charts (tallest first) into atlases of atlas_px^2; returns the number of atlases."""
    order = sorted(range(len(charts)), key=lambda i: (-charts[i].size_px[1], -charts[i].size_px[0], i))
    atlases: list[list[int]] = []   # per atlas: [x cursor, y of shelf, shelf height]
    for i in order:
        w, h = charts[i].size_px
        for a, (x, y, sh) in enumerate(atlases):
            if x + w <= atlas_px and y + h <= atlas_px and h <= sh:
                charts[i].atlas, charts[i].origin_px = a, (x, y)
                atlases[a][0] = x + w
                break
            if y + sh + h <= atlas_px and w <= atlas_px:   # open a new shelf below
                charts[i].atlas, charts[i].origin_px = a, (0, y + sh)
                atlases[a] = [w, y + sh, h]
                break
        else:
            charts[i].atlas, charts[i].origin_px = len(atlases), (0, 0)
            atlases.append([w, 0, h])
    return len(atlases)


@dataclass
class AtlasOutput:
    parts: list[str] = field(default_factory=list)       # OBJ paths relative to the scene folder
    textures: list[str] = field(default_factory=list)
    texture_px: list[int] = field(default_factory=list)
    n_faces: int = 0
    n_charts: int = 0


def _chart_uv(chart: Chart, atlas_px: int) -> np.ndarray:
    """(k, 2) OBJ texture coordinates (v from the bottom of the image) of a placed chart."""
    umin = chart.uv_m.min(axis=0)
    vmax = chart.uv_m[:, 1].max()
    col = chart.origin_px[0] + PAD + (chart.uv_m[:, 0] - umin[0]) / chart.texel_m + 0.5
    row = chart.origin_px[1] + PAD + (vmax - chart.uv_m[:, 1]) / chart.texel_m + 0.5
    return np.c_[col / atlas_px, 1.0 - row / atlas_px]


def _chart_grid(c: Chart) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) chart coordinates in metres of every texel of a chart's block (padding included)."""
    w, h = c.size_px
    umin = c.uv_m.min(axis=0)
    vmax = c.uv_m[:, 1].max()
    return np.meshgrid(umin[0] + (np.arange(w) - PAD) * c.texel_m, vmax - (np.arange(h) - PAD) * c.texel_m)


def _paint_atlas(charts: list[Chart], atlas_px: int, rng: np.random.Generator, profile=None,
                 module_rng: np.random.Generator | None = None, sunlight=None) -> np.ndarray:
    image = np.zeros((atlas_px, atlas_px, 3), np.uint8)
    noise = value_noise(rng, atlas_px, atlas_px)
    modules: dict = {}
    for c in charts:
        x0, y0 = c.origin_px
        w, h = c.size_px
        u, v = _chart_grid(c)
        module = None
        if module_rng is not None and c.material.pattern == "facade":
            if c.material not in modules:
                modules[c.material] = module_tile(module_rng, c.material.texel_m)
            module = modules[c.material]
        block = image[y0:y0 + h, x0:x0 + w]
        paint(block, noise[y0:y0 + h, x0:x0 + w], c.material, u, v, c.vertical, profile, module)
        if sunlight is not None:
            lit = sunlight(c, u, v)
            block[...] = np.clip(block * lit[..., None], 0, 255).astype(np.uint8)
    return image


def _obj_block(verts: np.ndarray, uv: np.ndarray, faces: np.ndarray, offset: int, normal: int | None = None) -> str:
    """OBJ text of one chart; `normal`: the 1-based index of a `vn` every corner takes (None: no normals)."""
    buf = io.StringIO()
    np.savetxt(buf, verts, fmt="v %.4f %.4f %.4f")
    np.savetxt(buf, uv, fmt="vt %.6f %.6f")
    f = faces + offset + 1
    if normal is None:
        np.savetxt(buf, np.repeat(f, 2, axis=1), fmt="f %d/%d %d/%d %d/%d")
    else:
        np.savetxt(buf, np.repeat(f, 2, axis=1), fmt=f"f %d/%d/{normal} %d/%d/{normal} %d/%d/{normal}")
    return buf.getvalue()


# A sunlit atlas already carries its light: its parts give every corner an upward normal, so that the
# renderer's own fixed light (0.64-1.0 of the texture by a face's direction) shades every face alike (measured
# with a grey box: 0.92-1.0 of the texture from any side, the rest a view-dependent term of pybullet's shader).
UP_NORMAL = "vn 0 0 1\n"


MAX_OWN_TEXTURE_PX = 4096      # a mesh's own texture larger than this is downscaled


def _own_part(mesh: trimesh.Trimesh, name: str, parts_dir: Path) -> tuple[str, str, int]:
    """Write a mesh with its own texture (UVs kept) as gt_parts/NAME.{obj,mtl,png}; (obj text, mtl, px)."""
    image = np.asarray(mesh.visual.material.image.convert("RGB"))
    scale = MAX_OWN_TEXTURE_PX / max(image.shape[:2])
    if scale < 1:
        image = cv2.resize(image, (int(image.shape[1] * scale), int(image.shape[0] * scale)), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(parts_dir / f"{name}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 3])
    mtl = f"newmtl {name}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd {name}.png\n"
    (parts_dir / f"{name}.mtl").write_text(mtl)
    block = _obj_block(np.asarray(mesh.vertices), np.asarray(mesh.visual.uv), np.asarray(mesh.faces), 0)
    (parts_dir / f"{name}.obj").write_text(f"mtllib {name}.mtl\nusemtl {name}\n" + block)
    return block, mtl, int(max(image.shape[:2]))


def write_textured(meshes: list[tuple[trimesh.Trimesh, Material | None]], out_dir: Path, seed: int,
                   atlas_px: int = 2048, progress=None, profile=None, sunlight=None) -> AtlasOutput:
    """Texture `meshes` and write `gt_parts/part_NN.{obj,mtl,png}` and `gt_mesh.{obj,mtl}` in out_dir.

    A mesh whose material is None keeps its own texture (its visual's UVs and image), written as a
    part of its own; the others are textured procedurally on shared atlases, by a surface profile
    (scenes.surfaces; None: clean) and lit by `sunlight` (scenes.shadows.Sunlight; None: unlit)."""
    own = [m for m, material in meshes if material is None and len(m.faces)]
    charts: list[Chart] = []
    for mesh, material in meshes:
        if material is not None and len(mesh.faces):
            charts.extend(make_charts(mesh, material, atlas_px))
    n_atlas = pack(charts, atlas_px)
    parts_dir = out_dir / "gt_parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    out = AtlasOutput(n_charts=len(charts))
    combined_obj = ["mtllib gt_mesh.mtl"]
    combined_mtl = []
    offset = 0
    for a in range(n_atlas):
        mine = [c for c in charts if c.atlas == a]
        rng = np.random.default_rng([seed, a])
        module_rng = np.random.default_rng([seed, a, 1]) if profile is not None and profile.module_windows else None
        image = _paint_atlas(mine, atlas_px, rng, profile, module_rng, sunlight)
        name = f"part_{a:02d}"
        cv2.imwrite(str(parts_dir / f"{name}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                    [cv2.IMWRITE_PNG_COMPRESSION, 3])
        mtl = f"newmtl {name}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd {name}.png\n"
        (parts_dir / f"{name}.mtl").write_text(mtl)
        combined_mtl.append(mtl.replace(f"map_Kd {name}.png", f"map_Kd gt_parts/{name}.png"))
        uvs = [_chart_uv(c, atlas_px) for c in mine]
        starts = np.cumsum([0] + [len(c.vertices) for c in mine])
        lit = sunlight is not None
        part_text = "".join(_obj_block(c.vertices, uv, c.faces, s, 1 if lit else None)
                            for c, uv, s in zip(mine, uvs, starts))
        (parts_dir / f"{name}.obj").write_text(f"mtllib {name}.mtl\n{UP_NORMAL if lit else ''}usemtl {name}\n" + part_text)
        # The combined OBJ holds the same charts with indices shifted past the atlases written before.
        combined_obj.append(f"usemtl {name}\n" + "".join(
            _obj_block(c.vertices, uv, c.faces, offset + s) for c, uv, s in zip(mine, uvs, starts)))
        offset += int(starts[-1])
        out.n_faces += sum(len(c.faces) for c in mine)
        out.parts.append(f"gt_parts/{name}.obj")
        out.textures.append(f"gt_parts/{name}.png")
        out.texture_px.append(atlas_px)
        if progress:
            progress(a + 1, n_atlas, "textures")
    for k, mesh in enumerate(own):
        name = f"part_{n_atlas + k:02d}"
        block, mtl, px = _own_part(mesh, name, parts_dir)
        n_v = len(mesh.vertices)
        combined_obj.append(f"usemtl {name}\n" + _obj_block(np.asarray(mesh.vertices), np.asarray(mesh.visual.uv),
                                                           np.asarray(mesh.faces), offset))
        combined_mtl.append(mtl.replace(f"map_Kd {name}.png", f"map_Kd gt_parts/{name}.png"))
        offset += n_v
        out.n_faces += len(mesh.faces)
        out.parts.append(f"gt_parts/{name}.obj")
        out.textures.append(f"gt_parts/{name}.png")
        out.texture_px.append(px)
    (out_dir / "gt_mesh.obj").write_text("\n".join(combined_obj))
    (out_dir / "gt_mesh.mtl").write_text("".join(combined_mtl))
    log.info("textured %d faces in %d charts on %d atlases of %d px", out.n_faces, len(charts), n_atlas, atlas_px)
    return out
