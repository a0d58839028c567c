import json
import os
import re
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from eval.reconstruction.sfm import FAILED, run_sfm
from eval.scoring.metrics import (
    MetricsConfig,
    compare,
    nearest_distances,
    voxel_downsample,
)
from sgpg.contract.files import dumps
from sgpg.geometry.camera import get_camera
from sgpg.geometry.orientation import cam_from_world


def _plane(n=200_000, seed=0, z=0.0):
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(0, 20, (n, 2)), np.full(n, z)]


def _plane_truth(density=400.0, z=0.0):
    import trimesh

    from eval.scoring.truth import ground_truth

    mesh = trimesh.Trimesh([[0, 0, z], [20, 0, z], [20, 20, z], [0, 20, z]], [[0, 1, 2], [0, 2, 3]], process=False)
    return ground_truth(mesh, density, 10_000_000, 0, ground_z=z)


def _box_truth(density=400.0):
    """A 6 m box on 40 x 40 m of ground (ground, four walls, a roof)."""
    import trimesh
    from shapely.geometry import box as sbox

    from eval.scoring.truth import ground_truth
    from scenes import geometry as geo

    fp = sbox(-5, -4, 5, 4)
    mesh = trimesh.util.concatenate([geo.prism(fp, 0.0, 6.0, bottom=False),
                                     geo.cap(sbox(-20, -20, 20, 20).difference(fp), 0.0)])
    return ground_truth(mesh, density, 10_000_000, 0, ground_z=0.0)


def test_identical_surfaces_score_one_and_precision_is_exact():
    gt = _plane_truth()
    m = compare(_plane(1_000_000), gt)          # 2,500 points per m^2 on the surface
    assert m["status"] == "ok"
    for d in ("0.05", "0.1", "0.2", "0.5"):
        assert m["precision"][d] == pytest.approx(1.0) and m["recall"][d] == pytest.approx(1.0)
        assert m["fscore"][d] == pytest.approx(1.0)
    # points on the surface are at distance 0 from it: precision is 1 at 2 cm too (to GT samples 5 cm apart,
    # or to 5 cm voxel centroids, it was not)
    assert m["precision"]["0.02"] == pytest.approx(1.0) and m["precision_90_m"] < 1e-4
    assert m["recall"]["0.02"] > 0.8


def test_scores_never_fall_with_the_threshold():
    """A dense surface with sparse outliers: precision and recall can only grow with the threshold."""
    rng = np.random.default_rng(3)
    dense = _plane(400_000, seed=4, z=0.01)
    outliers = np.c_[rng.uniform(0, 20, (3000, 2)), rng.uniform(0.15, 3.0, 3000)]
    m = compare(np.vstack([dense, outliers]), _plane_truth())
    for key in ("precision", "recall", "fscore"):
        values = [m[key][str(d)] for d in (0.02, 0.05, 0.1, 0.2, 0.5)]
        assert values == sorted(values), (key, values)
    assert m["precision"]["0.5"] > m["precision"]["0.1"]          # outliers between 0.15 and 0.5 m count at 0.5


def test_shifted_plane_gives_known_precision_and_recall():
    gt = _plane_truth()
    rec = _plane(seed=1, z=0.07)            # 7 cm above the GT everywhere
    m = compare(rec, gt)
    assert m["precision"]["0.05"] == 0.0 and m["recall"]["0.05"] == 0.0
    assert m["precision"]["0.1"] == pytest.approx(1.0)           # exact: every point is 7 cm off
    assert m["precision_90_m"] == pytest.approx(0.07, abs=1e-5)
    assert m["recall"]["0.1"] > 0.99
    # half the reconstruction missing: recall halves, precision stays
    m2 = compare(rec[rec[:, 0] < 10], gt)
    assert m2["precision"]["0.1"] == pytest.approx(1.0)
    assert m2["recall"]["0.1"] == pytest.approx(0.5, abs=0.01)
    assert m2["recall_90_m"] > 5.0


def test_a_dense_patch_does_not_outvote_a_sparse_one():
    """Precision weighs each 5 cm voxel of the reconstruction once: a patch ten times denser than the rest
    counts by its area, not its points."""
    gt = _plane_truth()
    good = _plane(50_000, seed=1, z=0.0)
    dense_bad = np.c_[np.random.default_rng(2).uniform(0, 2, (500_000, 2)), np.full(500_000, 0.3)]   # 4 m^2, 30 cm off
    m = compare(np.vstack([good, dense_bad]), gt)
    assert 0.95 < m["precision"]["0.1"] < 0.98                   # one 30 cm voxel in 32; by points 9%


def test_scores_per_class_and_without_the_ground():
    gt = _box_truth()
    roof = np.c_[np.random.default_rng(0).uniform(-5, 5, (40_000, 2)) * [1, 0.8], np.full(40_000, 6.0)]
    m = compare(roof, gt)
    bc = m["by_class"]
    assert set(bc) == {"ground", "wall", "roof", "other"}
    assert bc["roof"]["recall"]["0.1"] > 0.99 and bc["roof"]["precision"]["0.1"] == pytest.approx(1.0)
    assert bc["wall"]["recall"]["0.1"] < 0.03 and bc["ground"]["recall"]["0.1"] == 0.0   # the walls' top 10 cm
    assert bc["other"]["n_gt_points"] == 0
    # the roof (and the walls' top 10 cm, 3.6 m^2) is 84 of the 304 m^2 of buildings and of 1,824 m^2 with the ground
    assert m["without_ground"]["recall"]["0.1"] == pytest.approx(83.6 / 304, abs=0.01)
    assert m["recall"]["0.1"] == pytest.approx(83.6 / (304 + 1600 - 80), abs=0.005)
    assert m["without_ground"]["fscore"]["0.1"] > m["fscore"]["0.1"]


def test_doubling_the_gt_density_moves_no_figure_by_0p2_points():
    """Recall and its 90% distance are integrals over the surface sampled by the GT points: 400 per m^2 is
    enough that twice as many change them by less than 0.2 pt (and 2 mm)."""
    import trimesh

    rng = np.random.default_rng(5)
    base = _box_truth(400.0)
    pts = np.asarray(trimesh.sample.sample_surface(base.mesh, 600_000, seed=11)[0])
    part = pts[pts[:, 0] > -14.0]
    rec = part + rng.normal(0, 0.04, part.shape)             # a noisy reconstruction, a strip of ground missing
    a, b = compare(rec, base), compare(rec, _box_truth(800.0))
    for key in ("precision", "recall", "fscore"):
        for d in ("0.02", "0.05", "0.1", "0.2", "0.5"):
            assert abs(a[key][d] - b[key][d]) < 0.002, (key, d, a[key][d], b[key][d])
    assert abs(a["recall_90_m"] - b["recall_90_m"]) < 0.002 and a["precision_90_m"] == b["precision_90_m"]


def test_far_distances_are_close_to_exact():
    """Exact up to 1 m, within the coarse voxel's diagonal (0.43 m) beyond, never below 1 m there."""
    from scipy.spatial import cKDTree

    cloud = _plane(100_000)
    rng = np.random.default_rng(2)
    q = np.c_[rng.uniform(-5, 25, (2000, 2)), rng.uniform(-0.5, 6, 2000)]
    exact = cKDTree(cloud).query(q)[0]
    d = nearest_distances(cloud, q)
    near = exact < 1.0
    assert near.any() and (~near).any()
    assert np.array_equal(d[near], exact[near])
    assert (d[~near] >= 1.0).all() and np.abs(d[~near] - exact[~near]).max() <= 0.25 * np.sqrt(3)


def test_empty_reconstruction_is_zero_and_a_status():
    m = compare(np.zeros((0, 3)), _plane_truth(10.0))
    assert m["status"] == "empty reconstruction"
    assert all(v == 0.0 for v in m["precision"].values()) and all(v == 0.0 for v in m["recall"].values())
    assert m["by_class"]["roof"]["fscore"]["0.1"] == 0.0


def test_roi_crop_and_voxel_grid():
    gt = _plane_truth()
    m = compare(_plane(), gt, MetricsConfig(roi=((0, 0, -1), (5, 5, 1))))
    assert m["n_gt_points"] < len(gt.samples) / 10
    pts = np.array([[0.01, 0.01, 0.0], [0.02, 0.02, 0.0], [0.3, 0.0, 0.0]])
    ds = voxel_downsample(pts, 0.05)
    assert len(ds) == 2


def _render_set(world, cam, poses, folder, rng):
    from sim.camera import render

    folder.mkdir(parents=True, exist_ok=True)
    caps = []
    for k, (C, yaw, pitch) in enumerate(poses):
        cfw = cam_from_world(np.array(C), np.radians(yaw), np.radians(pitch))
        img = render(world, cam, cfw)
        cv2.imwrite(str(folder / f"{k:04d}.png"), img[:, :, ::-1])
        caps.append({"image": f"images/{k:04d}.png", "viewpoint_id": k, "position_commanded": C, "position_actual": C,
                     "position_reported": (np.array(C) + rng.normal(0, [0.02, 0.02, 0.03])).tolist(),
                     "cam_from_world": cfw.tolist(), "yaw_deg": yaw, "pitch_deg": pitch, "t_s": float(k), "energy_j": 0.0})
    return caps


def _stage(run, name, cfg=None):
    from eval.config import RunConfig
    from eval.pipeline.runner import Runner, get_stage

    Runner(run, cfg or RunConfig()).execute(get_stage(name), force=True)


# the tests of the shared model run on one pytest-xdist worker (`--dist loadgroup`), which builds it once
SHARED_MODEL = pytest.mark.xdist_group("small_run")


@pytest.fixture(scope="module")
def small_run(mini_scene, mini_plan, tmp_path_factory):
    """A run folder with 20 simulator-rendered views of the mini block building, reconstructed."""
    from sim.world import World

    run = tmp_path_factory.mktemp("run")
    os.symlink(mini_scene, run / "scene")
    result, _ = mini_plan
    plan = json.loads(dumps(result.plan))
    plan["camera"] = get_camera("p4rtk_sim").to_dict()
    (run / "plan.json").write_text(json.dumps(plan))
    poses = [([x, y, 20.0], 0.0, -75.0) for y in (-12.0, -8.0, -4.0, 0.0) for x in (-13.0, -9.0, -5.0, -1.0, 3.0)]
    world = World(mini_scene, collision=False)
    try:
        caps = _render_set(world, get_camera("p4rtk_sim"), poses, run / "flight" / "images", np.random.default_rng(0))
    finally:
        world.close()
    (run / "flight" / "captures.json").write_text(json.dumps(caps))
    from eval.config import RunConfig
    from sgpg.options import set_path

    # dense stereo from 6 of the 20 references and 2,048 SIFT features an image instead of 4,096: the tests need a
    # model, not all of it (the end-to-end smoke run has the defaults)
    cfg = set_path(set_path(RunConfig(), "reconstruct.dense.max_images", 6), "reconstruct.sfm.max_num_features", 2048)
    _stage(run, "reconstruct", cfg)
    return run


@pytest.mark.slow
@SHARED_MODEL
def test_sfm_registers_and_aligns(small_run):
    s = json.loads((small_run / "recon" / "summary.json").read_text())
    sfm = s["sfm"]
    assert sfm["status"] == "ok"
    assert sfm["n_registered"] >= 0.9 * sfm["n_images"]
    import pycolmap

    rec = pycolmap.Reconstruction(small_run / "recon" / "sparse")
    caps = {c["image"].split("/")[1]: c for c in json.loads((small_run / "flight" / "captures.json").read_text())}
    err = [np.linalg.norm(im.projection_center() - caps[im.name]["position_actual"]) for im in rec.images.values() if im.has_pose]
    assert np.mean(err) < 0.05
    assert sfm["reprojection_error_px"] < 1.0
    assert (small_run / "recon" / "colmap.log").stat().st_size > 0
    assert s["dense"]["n_points"] > 10_000


@pytest.mark.slow
@SHARED_MODEL
def test_global_mapper_registers_and_aligns_the_same_matches(small_run, tmp_path):
    import shutil

    from eval.reconstruction.sfm import SfMConfig, align, map_images
    from sgpg.contract.records import read_captures

    shutil.copy(small_run / "recon" / "database.db", tmp_path / "database.db")
    (tmp_path / "sparse").mkdir()
    rec = map_images(tmp_path / "database.db", small_run / "flight" / "images", tmp_path / "sparse",
                     SfMConfig(mapper="global"), tmp_path / "colmap.log")
    caps = {c.image_name: c for c in read_captures(small_run / "flight" / "captures.json")}
    assert rec is not None and rec.num_reg_images() >= 0.9 * len(caps)
    assert align(rec, caps) < 0.1
    err = [np.linalg.norm(im.projection_center() - caps[im.name].position_actual) for im in rec.images.values()
           if im.has_pose]
    assert np.mean(err) < 0.1                      # no position priors: the similarity to them places the model
    log = (tmp_path / "colmap.log").read_text()
    assert "global_positioning" in log                          # GLOMAP ran, not the incremental mapper
    # global positioning took the longest tracks only (global_tracks_per_view), not all of them
    before, after = map(int, re.search(r"Before filtering: (\d+), after filtering: (\d+)", log).groups())
    assert after < 0.5 * before


@pytest.mark.slow
@SHARED_MODEL
def test_evaluate_and_recording(small_run):
    from eval.config import RunConfig
    from sgpg.options import set_path

    _stage(small_run, "evaluate", set_path(RunConfig(), "evaluate.recording", True))
    m = json.loads((small_run / "metrics.json").read_text())
    for key in ("precision", "recall", "fscore", "precision_90_m", "recall_90_m", "n_images", "n_registered", "status"):
        assert key in m
    assert m["status"] == "ok" and m["precision"]["0.1"] > 0.8
    assert (small_run / "report.md").is_file() and (small_run / "report.png").is_file()
    assert (small_run / "evaluation" / "distances.npz").is_file()
    rrd = small_run / "run.rrd"
    assert rrd.is_file()
    rerun = shutil.which("rerun") or os.path.join(os.path.dirname(sys.executable), "rerun")
    out = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


@pytest.mark.slow
def test_blank_images_fail_cleanly(tmp_path):
    from sgpg.contract.records import CaptureRecord

    folder = tmp_path / "flight" / "images"
    folder.mkdir(parents=True)
    caps = []
    for k in range(8):
        cv2.imwrite(str(folder / f"{k:04d}.png"), np.full((384, 512, 3), 128, np.uint8))
        p = np.array([k * 2.0, 0.0, 20.0])
        caps.append(CaptureRecord(f"images/{k:04d}.png", k, p, p, p, np.eye(3, 4), 0.0, -90.0, float(k), 0.0))
    res = run_sfm(caps, folder, get_camera("p4rtk_sim").scaled(0.5), tmp_path / "recon")
    assert res.status == FAILED and res.n_registered == 0


def test_patchmatch_is_guarded_without_cuda(tmp_path):
    from eval.reconstruction.dense import DenseConfig, cuda_available, run_dense

    if cuda_available():
        pytest.skip("a CUDA build is installed: the guard does not apply")
    with pytest.raises(RuntimeError, match="needs CUDA"):
        run_dense(None, tmp_path, np.eye(3), tmp_path / "d.ply", DenseConfig(method="patchmatch"))


def test_consistent_depth_takes_the_median_of_the_largest_agreeing_group():
    import warnings

    from eval.reconstruction.dense import _masked_median, consistent_depth

    rng = np.random.default_rng(5)
    for k in (2, 3, 4, 5):
        maps = rng.uniform(1, 50, (k, 60, 80)).astype(np.float32)
        maps[rng.random(maps.shape) < 0.3] = np.nan
        mask = (rng.random(maps.shape) < 0.6) & np.isfinite(maps)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            want = np.nanmedian(np.where(mask, maps, np.nan), axis=0)
        got = _masked_median(maps, mask)
        assert np.array_equal(np.isnan(want), np.isnan(got)) and np.array_equal(want[~np.isnan(want)], got[~np.isnan(got)])
    # three maps agree at 10 m (one a little off), one is an outlier at 20 m: the three win
    maps = np.stack([np.full((2, 2), 10.0), np.full((2, 2), 10.05), np.full((2, 2), 9.98), np.full((2, 2), 20.0)])
    z, ok = consistent_depth(maps.astype(np.float32), 0.01, 2)
    assert ok.all() and np.allclose(z, 10.0)


def test_stereo_scale_halves_only_what_stays_at_or_below_the_limit():
    from eval.reconstruction.dense import (
        DenseConfig,
        fusion_voxel,
        scaled_K,
        stereo_scale,
    )

    cfg = DenseConfig(max_gsd_m=0.05)
    assert [stereo_scale(cfg, g) for g in (0.05, 0.03, 0.022, 0.02, 0.01, 0.013)] == [1.0, 1.0, 0.5, 0.5, 0.25, 0.5]
    assert stereo_scale(DenseConfig(), 0.01) == 1.0 and stereo_scale(cfg, None) == 1.0 and stereo_scale(cfg, float("nan")) == 1.0
    assert fusion_voxel(cfg, 0.02) == pytest.approx(0.04) and fusion_voxel(DenseConfig(), 0.02) == pytest.approx(0.02)
    # the size rule: the real P4RTK's 4864 px halved twice to 1216, an 8192 px frame three times; the _sim cameras kept
    assert [stereo_scale(DenseConfig(), 0.02, w) for w in (1024, 2432, 4864, 8192)] == [1.0, 0.5, 0.25, 0.125]
    assert stereo_scale(cfg, 0.011, 4864) == 0.25 and stereo_scale(DenseConfig(max_image_px=0), 0.02, 8192) == 1.0
    assert fusion_voxel(DenseConfig(), 0.02, 4864) == pytest.approx(0.08)
    K = np.array([[800.0, 0, 512], [0, 800, 384], [0, 0, 1]])
    # a pixel's continuous coordinate scales with the image: the centre of the image stays its centre
    assert np.allclose(scaled_K(K, 0.5) @ [0, 0, 1], [256, 192, 1]) and np.allclose(scaled_K(K, 0.5)[0, 0], 400)
    with pytest.raises(Exception, match="max_gsd_m"):
        DenseConfig(max_gsd_m=-0.1)


def test_the_report_says_which_thresholds_the_stereo_scale_limits():
    from eval.reconstruction.dense import _stereo_gsd
    from eval.reporting.report import _stereo_scale

    assert _stereo_gsd(0.026, 0.25) == pytest.approx(0.104) and _stereo_gsd(None, 0.25) is None
    said = " ".join(_stereo_scale(0.09, 0.25, ["0.02", "0.05", "0.1", "0.2", "0.5"]))
    assert "1/4 size" in said and "9.0 cm" in said and "0.02, 0.05, 0.1 m" in said and "0.2" not in said
    said = " ".join(_stereo_scale(0.02, 1.0, ["0.02", "0.05", "0.1"]))
    assert "full size" in said and "0.02 m" in said and "0.05" not in said
    assert _stereo_scale(0.01, 1.0, ["0.02", "0.05"]) == ["Dense stereo ran at full size: a stereo pixel is 1.0 cm on the model.", ""]
    assert _stereo_scale(None, None, ["0.1"]) == []


@pytest.mark.slow
@SHARED_MODEL
def test_dense_on_half_size_images_lands_on_the_surface(small_run, mini_scene):
    """The downscaled stereo path: depth maps from half-size images, back-projected with the scaled
    intrinsics, lie on the building as the full-size ones do (a wrong K would miss it by metres)."""
    import pycolmap

    from eval.reconstruction.dense import DenseConfig, run_dense
    from eval.scoring.evaluate import _read_ply
    from eval.scoring.metrics import scene_ground_truth

    rec = pycolmap.Reconstruction(small_run / "recon" / "sparse")
    K = get_camera("p4rtk_sim").K
    gt = scene_ground_truth(mini_scene, MetricsConfig(gt_density=200.0))
    scores = {}
    for name, cfg in (("full", DenseConfig(max_images=2)), ("half", DenseConfig(max_images=2, max_gsd_m=0.05))):
        res = run_dense(rec, small_run / "flight" / "images", K, small_run / f"dense_{name}.ply", cfg, gsd_m=0.025)
        pts = _read_ply(small_run / f"dense_{name}.ply")
        scores[name] = (compare(pts, gt, MetricsConfig())["precision"]["0.1"], res.n_points)
    assert scores["half"][0] > 0.8 and scores["full"][0] > 0.8
    assert scores["half"][1] < 0.5 * scores["full"][1]       # a quarter of the pixels, a 5 cm voxel


@pytest.mark.slow
@SHARED_MODEL
def test_reference_subset_of_a_real_model_keeps_every_cell_seen(small_run):
    """On the 20-image grid (about 5 views over each point) a cover of 1 and of 2 take fewer references
    than there are candidates, and every cell of the sparse model stays seen as often as asked."""
    import pycolmap

    from eval.reconstruction.dense import DenseConfig, _pairs, seen_points
    from eval.reconstruction.dense_refs import seen_cells, select_references

    rec = pycolmap.Reconstruction(small_run / "recon" / "sparse")
    cands = sorted(_pairs(rec, DenseConfig()))
    assert len(cands) >= 15
    points = {i: seen_points(rec, i) for i in cands}
    cells, n = seen_cells([points[i] for i in cands], 0.5)
    seen = np.zeros(n, int)
    for c in cells:
        seen[c] += 1
    sizes = {}
    for cover in (1, 2):
        refs = select_references(points, cover, 0.5)
        got = np.zeros(n, int)
        for i in refs:
            got[cells[cands.index(i)]] += 1
        assert np.all(got >= np.minimum(seen, cover))
        sizes[cover] = len(refs)
    assert sizes[1] < sizes[2] < len(cands)
    assert select_references(points, 0, 0.5) == cands


def test_consistent_depth_equals_the_median_of_each_members_group():
    """The one-sort version against the definition: per pixel, the members within tol of member a for
    the first a with the most such members, and their median."""
    from eval.reconstruction.dense import consistent_depth

    rng = np.random.default_rng(11)
    for k in (2, 4, 5):
        maps = rng.choice([10.0, 10.05, 10.2, 30.0], size=(k, 40, 50)).astype(np.float32)
        maps[rng.random(maps.shape) < 0.2] = np.nan
        z, ok = consistent_depth(maps, 0.01, 2)
        for v, u in zip(*np.nonzero(np.ones((40, 50)))):
            col = maps[:, v, u]
            with np.errstate(invalid="ignore"):
                groups = [np.abs(col - col[a]) <= 0.01 * col[a] for a in range(k)]
            sizes = [int(g.sum()) for g in groups]
            if max(sizes) == 0:
                assert np.isnan(z[v, u]) and not ok[v, u]
                continue
            g = groups[int(np.argmax(sizes))]
            assert z[v, u] == pytest.approx(float(np.median(col[g])), rel=1e-6) and ok[v, u] == (max(sizes) >= 2)


@pytest.mark.slow
@SHARED_MODEL
def test_ground_control_moves_a_shifted_model_back(small_run):
    """The shared model moved 30 cm east and 20 cm up (a sortie's RTK bias) is brought back within 6 cm (from
    36 cm) by five targets laid and marked by sim.gcp from the photographs' true poses."""
    from types import SimpleNamespace

    import pycolmap

    from eval.reconstruction.gcp import georegister, read_gcps
    from sim.gcp import GcpConfig, write_gcps
    from sim.world import World

    rec = pycolmap.Reconstruction(small_run / "recon" / "sparse")
    rec.transform(pycolmap.Sim3d(1.0, pycolmap.Rotation3d(), np.array([0.3, 0.0, 0.2])))
    caps = json.loads((small_run / "flight" / "captures.json").read_text())
    caps = [SimpleNamespace(image=c["image"], position_actual=np.array(c["position_actual"]),
                            cam_from_world=np.array(c["cam_from_world"])) for c in caps]
    world = World(small_run / "scene", egl=False)
    try:
        fp = [o["footprint"] for o in world.scene.raw["objects"]]
        write_gcps(small_run / "gcp.json", world, caps, get_camera("p4rtk_sim"), None,
                   np.array([[-16.0, -6.0], [8.0, 20.0]]), 0.0, 30.0, GcpConfig(5), 0, fp)
    finally:
        world.close()

    def off():
        return np.mean([np.linalg.norm(im.projection_center() - c.position_actual)
                        for im in rec.images.values() if im.has_pose
                        for c in caps if c.image.endswith(im.name)])

    before = off()
    done = georegister(rec, read_gcps(small_run / "gcp.json"))
    assert before > 0.3 and done["applied"] and done["triangulated"] >= 3
    after = off()                                       # the 20-view model's own error is a few cm (5 cm mean above)
    assert after < 0.06 and after < before / 6
    assert done["residual_after"]["xy_m"] < 0.05 and done["residual_after"]["z_m"] < 0.05
    assert done["to_true_after"]["z_m"] < done["to_true_before"]["z_m"] / 4


def test_a_block_off_its_reported_positions_fails_triangulation():
    from eval.reconstruction.sfm import SfMConfig, off_positions

    cfg = SfMConfig()                                  # declared RTK accuracy (2, 2, 3) cm: |sigma| 4.1 cm
    assert off_positions(0.033, cfg) is None           # the worst good block measured (zhlp inter proxy, 45-45)
    assert off_positions(0.40, cfg) is None            # under 10 sigma
    reason = off_positions(7.77, cfg)                  # zhlp box 53-53 seed 1: 40 of 73 images in a wrong model
    assert reason and "7.77 m" in reason and "188 x" in reason
    assert off_positions(7.77, SfMConfig(prior_sigma_m=(1.5, 1.5, 3.0))) is None   # a user without RTK declares metres
    with pytest.raises(Exception, match="max_alignment_sigmas"):
        SfMConfig(max_alignment_sigmas=0.0)


@pytest.mark.slow
@SHARED_MODEL
def test_the_alignment_check_tells_a_true_report_from_a_folded_one(small_run):
    """The shared model aligned to its own reported positions passes; aligned to positions that fold the block
    (the right half of the images reported 1.5 m higher, as a model bent at its middle would sit) it fails."""
    from types import SimpleNamespace

    import pycolmap

    from eval.reconstruction.sfm import SfMConfig, align, off_positions

    caps = json.loads((small_run / "flight" / "captures.json").read_text())
    by_name = {c["image"].split("/")[1]: SimpleNamespace(position_reported=np.array(c["position_reported"], float))
               for c in caps}
    good = align(pycolmap.Reconstruction(small_run / "recon" / "sparse"), by_name)
    assert good is not None and off_positions(good, SfMConfig()) is None
    for c in by_name.values():
        if c.position_reported[0] > -5.0:
            c.position_reported = c.position_reported + np.array([0.0, 0.0, 1.5])
    folded = align(pycolmap.Reconstruction(small_run / "recon" / "sparse"), by_name)
    assert folded is not None and off_positions(folded, SfMConfig()) is not None
