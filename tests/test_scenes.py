import hashlib
import json

import cv2
import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import Polygon

from scenes.build import write_scene
from scenes.catalog import SCENES, get_spec
from sgpg.errors import InputError


def _digest(folder):
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_contract_files(mini_scene):
    meta = json.loads((mini_scene / "scene.json").read_text())
    for key in ("origin", "bounds", "objects", "units", "gt", "proxies"):
        assert key in meta
    assert meta["units"] == "m"
    assert set(meta["proxies"]) == {"box", "coarse", "inter"}
    for kind, info in meta["proxies"].items():
        assert (mini_scene / info["mesh"]).is_file()
    assert (mini_scene / meta["gt"]["mesh"]).is_file()
    for part in meta["gt"]["parts"]:
        obj = (mini_scene / part).read_text()
        assert "usemtl" in obj and "mtllib" in obj
        mtl = (mini_scene / part).with_suffix(".mtl").read_text()
        assert "map_Kd" in mtl


def test_determinism(tmp_path):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    write_scene(get_spec("mini", 3), a)
    write_scene(get_spec("mini", 3), b)
    write_scene(get_spec("mini", 4), c)
    assert _digest(a) == _digest(b)
    assert _digest(a) != _digest(c)


def _xy_cover(mesh: trimesh.Trimesh, zmin: float = 0.05):
    """Union of the XY projections of the mesh faces that stand above the ground."""
    tris = mesh.vertices[mesh.faces]
    above = tris[:, :, 2].max(axis=1) > zmin
    polys = [Polygon(t[:, :2]).buffer(1e-3) for t in tris[above] if Polygon(t[:, :2]).area > 1e-6]
    return shapely.union_all(polys)


@pytest.mark.parametrize("kind", ["box", "coarse"])
def test_2p5d_proxies_cover_buildings(mini_scene, kind):
    meta = json.loads((mini_scene / "scene.json").read_text())
    proxy = trimesh.load(mini_scene / f"proxy_{kind}.obj", force="mesh")
    cover = _xy_cover(proxy)
    for obj in meta["objects"]:
        if obj["in_2p5d"]:
            fp = Polygon(obj["footprint"])
            assert cover.buffer(0.01).contains(fp), obj["id"]
            # and the proxy reaches the roof height
            inside = proxy.vertices[shapely.contains_xy(fp.buffer(0.01), proxy.vertices[:, 0], proxy.vertices[:, 1])]
            assert inside[:, 2].max() >= obj["roof_z"] - 1e-6


def test_proxy_sanity(mini_scene):
    meta = json.loads((mini_scene / "scene.json").read_text())
    inter = trimesh.load(mini_scene / "proxy_inter.obj", force="mesh")
    gt = trimesh.load(mini_scene / "gt_mesh.obj", force="mesh")
    assert len(inter.faces) < meta["gt"]["n_faces"] == len(gt.faces)
    # the inter proxy keeps the GT's shape: its bounds match within a tree crown's roughness
    np.testing.assert_allclose(inter.bounds, gt.bounds, atol=1.0)
    box = trimesh.load(mini_scene / "proxy_box.obj", force="mesh")
    assert box.is_watertight is False or box.is_volume  # solids are closed; ground is an open sheet
    assert (box.vertices[:, 2] >= -1e-9).all()


def test_textures_present_and_not_flat(mini_scene):
    meta = json.loads((mini_scene / "scene.json").read_text())
    gt = trimesh.load(mini_scene / meta["gt"]["parts"][0], force="mesh")
    uv = gt.visual.uv
    assert uv is not None and len(uv) == len(gt.vertices)
    assert (uv >= 0).all() and (uv <= 1).all()
    for tex in meta["gt"]["textures"]:
        img = cv2.imread(str(mini_scene / tex), cv2.IMREAD_GRAYSCALE)
        assert img.shape[0] >= 1024
        # high-frequency content: the Laplacian is far from zero nearly everywhere that is painted
        lap = np.abs(cv2.Laplacian(img, cv2.CV_32F))
        painted = img > 0
        assert np.median(lap[painted]) > 2.0
        assert len(cv2.SIFT_create().detect(img[:1024, :1024], None)) > 500


def test_every_gt_face_is_textured(mini_scene):
    meta = json.loads((mini_scene / "scene.json").read_text())
    n = 0
    for part in meta["gt"]["parts"]:
        faces = [l for l in (mini_scene / part).read_text().splitlines() if l.startswith("f ")]
        assert all("/" in f for f in faces)   # every face corner has a texture coordinate
        n += len(faces)
    assert n == meta["gt"]["n_faces"]


def test_no_bottom_faces_in_gt(mini_scene):
    gt = trimesh.load(mini_scene / "gt_mesh.obj", force="mesh")
    centres = gt.triangles_center
    down = gt.face_normals[:, 2] < -0.99
    # nothing faces down at ground level (hidden faces are not part of the GT)
    assert not (down & (centres[:, 2] < 0.05)).any()


def test_scene_catalog_and_errors():
    assert {"mini", "zhlp", "town", "school", "campus"} <= set(SCENES)
    with pytest.raises(InputError, match="unknown scene"):
        get_spec("atlantis")
    with pytest.raises(InputError, match="campus area"):
        get_spec("campus", 0, area_m2=1e7)


@pytest.mark.parametrize("name", ["zhlp", "town", "school"])
def test_builtin_specs_are_sane(name):
    spec = get_spec(name)
    xmin, ymin, xmax, ymax = spec.bounds
    site = shapely.geometry.box(xmin, ymin, xmax, ymax)
    buildings = [o for o in spec.objects if o.in_2p5d]
    assert len(buildings) >= 3
    for o in spec.objects:
        assert site.contains(o.footprint), o.id
    # buildings do not overlap each other
    for i, a in enumerate(buildings):
        for b in buildings[i + 1:]:
            assert a.footprint.intersection(b.footprint).area < 1e-6, (a.id, b.id)
    assert len({round(o.z_max, 1) for o in buildings}) >= 2   # different heights


def test_school_has_overhang_and_courtyard():
    spec = get_spec("school")
    kinds = {o.id: o for o in spec.objects}
    assert len(kinds["courtyard"].footprint.interiors) == 1
    hall = kinds["suspended"]
    assert hall.ground_cut.area < 0.1 * hall.footprint.area   # open ground under the block


def test_campus_scales_with_area():
    small, large = get_spec("campus", 0, area_m2=10_000), get_spec("campus", 0, area_m2=90_000)
    assert len(large.objects) > 4 * len(small.objects)
