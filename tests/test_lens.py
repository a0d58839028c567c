"""The simulated lens (sim.lens) and the calibration error of what SfM solves for (eval.reconstruction.calibration)."""

import numpy as np
import pytest

from eval.reconstruction.calibration import calibration_error, undistorter
from sgpg.errors import InputError
from sgpg.geometry.camera import get_camera
from sim.lens import Lens, distort, distortion_maps, get_lens, undistorted_rays

CAM = get_camera("p4rtk_sim")
P4 = get_lens("p4rtk_2018")


def test_the_maps_send_every_pixel_to_its_undistorted_ray_on_the_canvas():
    mx, my, canvas = distortion_maps(CAM, P4)
    true = P4.true_camera(CAM)
    assert (canvas.width, canvas.height) > (CAM.width, CAM.height)      # barrel: the frame sees wider than a pinhole
    for u, v in ((0.5, 0.5), (511.5, 383.5), (1023.5, 767.5), (100.5, 700.5)):
        ray = undistorted_rays(true, P4.k, np.array([[u, v]]))[0]
        on_canvas = ray * [canvas.fx, canvas.fy] + [canvas.cx, canvas.cy] - 0.5
        assert [mx[int(v), int(u)], my[int(v), int(u)]] == pytest.approx(on_canvas, abs=1e-3)
        assert distort(true, P4.k, ray[None])[0] == pytest.approx([u, v], abs=1e-4)
    # the corners move by tens of pixels: this lens is not a pinhole
    corner = distort(true, P4.k, np.array([[(0.5 - true.cx) / true.fx, (0.5 - true.cy) / true.fy]]))[0]
    assert np.hypot(*(corner - 0.5)) > 20


def test_a_lens_that_folds_the_image_is_refused():
    folding = Lens("folding", (-0.9, 0.0, 0.0, 0.0, 0.0), (1.0, 1.0), (0.0, 0.0))
    with pytest.raises(InputError, match="folds the image"):
        distortion_maps(CAM, folding)
    with pytest.raises(InputError, match="unknown lens"):
        get_lens("fisheye")


def test_calibration_error_is_zero_for_the_truth_and_large_for_the_nominal_pinhole():
    truth = P4.to_dict(CAM)
    exact = {"model": "FULL_OPENCV", **{k: truth[k] for k in ("fx", "fy", "cx", "cy", "width", "height")},
             "k": truth["k"] + [0.0, 0.0, 0.0]}
    e = calibration_error(exact, truth)
    assert e["reprojection_max_px"] < 1e-3 and abs(e["focal_error_pct"]) < 1e-9
    nominal = {"model": "PINHOLE", "fx": CAM.fx, "fy": CAM.fy, "cx": CAM.cx, "cy": CAM.cy, "k": [],
               "width": CAM.width, "height": CAM.height}
    e = calibration_error(nominal, truth)
    assert e["reprojection_max_px"] > 20 and e["principal_point_error_px"] > 5 and e["focal_error_pct"] < -0.1
    assert calibration_error(nominal, None)["truth"].startswith("the plan's pinhole")


def test_the_unrotated_error_leaves_out_what_the_attitude_absorbs():
    """A principal point 14 px off is nearly a turned camera (under 1 px RMS left after the best rotation); a k1 5%
    off is not (all of it left)."""
    from eval.reconstruction.calibration import factory_lens

    truth = P4.to_dict(CAM)
    e = calibration_error(factory_lens(truth, (0.0, 10.0, -10.0)) | {"model": "FULL_OPENCV"}, truth)
    assert e["reprojection_rms_px"] > 14.0 and e["unrotated_rms_px"] < 1.0
    k1 = truth | {"model": "FULL_OPENCV", "k": [truth["k"][0] * 1.05, *truth["k"][1:]]}
    e = calibration_error(k1, truth)
    assert e["unrotated_rms_px"] > 2.5 and e["unrotated_rms_px"] == pytest.approx(e["reprojection_rms_px"], rel=0.02)


def test_the_factory_camera_is_the_lens_the_photographs_carry_and_the_others_start_from_the_nominal_one():
    from eval.reconstruction.calibration import initial_camera

    truth = P4.to_dict(CAM)
    model, params = initial_camera(CAM, "FACTORY", truth)
    p = [float(v) for v in params.split(",")]
    assert model == "FULL_OPENCV" and len(p) == 12 and p[9:] == [0.0, 0.0, 0.0]
    est = {"model": model, "fx": p[0], "fy": p[1], "cx": p[2], "cy": p[3], "k": p[4:], "width": CAM.width,
           "height": CAM.height}
    assert calibration_error(est, truth)["reprojection_max_px"] < 1e-3
    assert initial_camera(CAM, "FACTORY", None) == ("PINHOLE", f"{CAM.fx},{CAM.fy},{CAM.cx},{CAM.cy}")
    model, params = initial_camera(CAM, "OPENCV", truth)
    assert model == "OPENCV" and [float(v) for v in params.split(",")] == [CAM.fx, CAM.fy, CAM.cx, CAM.cy, 0, 0, 0, 0]
    # FACTORY_REFINED starts there too; a stated factory error moves focal length and centre (only)
    assert initial_camera(CAM, "FACTORY_REFINED", truth) == initial_camera(CAM, "FACTORY", truth)
    _, params = initial_camera(CAM, "FACTORY_REFINED", truth, (1.0, 4.0, -3.0))
    q = [float(v) for v in params.split(",")]
    assert q[:4] == pytest.approx([truth["fx"] * 1.01, truth["fy"] * 1.01, truth["cx"] + 4, truth["cy"] - 3])
    assert q[4:] == p[4:]


def test_the_factory_error_is_a_setting_unset_by_default():
    from eval.config import RunConfig
    from eval.overrides import apply_set

    cfg = apply_set(RunConfig(), "reconstruct.sfm.factory_error=0.3,4,-3")
    assert cfg.reconstruct.sfm.factory_error == (0.3, 4.0, -3.0) and RunConfig().reconstruct.sfm.factory_error is None


def test_a_runs_sfm_camera_names_the_factory_error_it_was_told():
    from eval.reconstruction.calibration import camera_label

    assert camera_label({"camera_model": "FACTORY_REFINED", "factory_error": [0.3, 10, -10]}) == \
        "FACTORY_REFINED (factory +0.3%, +10, -10 px)"
    assert camera_label({"camera_model": "FACTORY", "factory_error": None}) == "FACTORY"
    assert camera_label({"camera_model": "OPENCV", "factory_error": [0.3, 10, -10]}) == "OPENCV"   # not used by it
    assert camera_label({}) is None


def test_undistorting_with_the_true_lens_undoes_the_simulated_one():
    """A checkerboard rendered through the lens and undistorted with the truth is the pinhole image again."""
    import cv2

    mx, my, canvas = distortion_maps(CAM, P4)
    true = P4.true_camera(CAM)
    # the pinhole image of the true camera: a board of 32 px squares, drawn on the canvas in the true camera's frame
    u, v = np.meshgrid(np.arange(canvas.width) + 0.5, np.arange(canvas.height) + 0.5)
    xu, yv = (u - canvas.cx) / canvas.fx * true.fx + true.cx, (v - canvas.cy) / canvas.fy * true.fy + true.cy
    board = ((np.floor(xu / 32) + np.floor(yv / 32)) % 2 * 255).astype(np.uint8)
    photo = cv2.remap(board, mx, my, cv2.INTER_LINEAR)
    est = {"model": "OPENCV5", **{k: getattr(true, k) for k in ("fx", "fy", "cx", "cy", "width", "height")},
           "k": list(P4.k)}
    flat = undistorter(est)(photo).astype(float)
    uu, vv = np.meshgrid(np.arange(CAM.width) + 0.5, np.arange(CAM.height) + 0.5)
    expect = ((np.floor(uu / 32) + np.floor(vv / 32)) % 2 * 255)
    inner = (slice(80, 688), slice(100, 924))                       # away from the black border undistortion leaves
    assert np.mean(np.abs(flat[inner] - expect[inner]) > 128) < 0.02


@pytest.mark.slow
def test_sfm_self_calibrates_the_lens_from_the_nominal_camera(mini_scene, tmp_path):
    """24 views around mini's block photographed through the P4RTK lens (four sides, two tilts): OPENCV, started
    from the nominal camera, registers them all and lands every pixel's ray within 2 px RMS of where the lens
    puts it; FACTORY, the lens given, registers them all and keeps it."""
    import cv2

    from eval.reconstruction.calibration import estimated, factory_lens
    from eval.reconstruction.sfm import SfMConfig, five_term, run_sfm
    from sgpg.contract.records import CaptureRecord
    from sgpg.geometry.orientation import cam_from_world
    from sim.camera import render
    from sim.lens import apply
    from sim.world import World

    maps = distortion_maps(CAM, P4)
    folder = tmp_path / "flight" / "images"
    folder.mkdir(parents=True)
    rng = np.random.default_rng(0)
    caps = []
    world = World(mini_scene, collision=False)
    try:
        centre, poses = np.array([-5.0, 3.5]), []
        for az in range(0, 360, 30):                           # a ring around the block, looking at it
            for r, h in ((22.0, 14.0), (16.0, 24.0)):
                a = np.radians(az)
                C = [centre[0] + r * np.sin(a), centre[1] + r * np.cos(a), h]
                yaw = (az + 180.0 + 180.0) % 360.0 - 180.0
                poses.append((C, yaw, -float(np.degrees(np.arctan2(h - 4.0, r)))))
        for k, (C, yaw, pitch) in enumerate(poses):
            cfw = cam_from_world(np.array(C), np.radians(yaw), np.radians(pitch))
            cv2.imwrite(str(folder / f"{k:04d}.png"), apply(render(world, maps[2], cfw), maps)[:, :, ::-1])
            reported = np.array(C) + rng.normal(0, [0.02, 0.02, 0.03])
            caps.append(CaptureRecord(f"images/{k:04d}.png", k, np.array(C), np.array(C), reported, cfw, yaw, pitch,
                                      float(k), 0.0))
    finally:
        world.close()
    res = run_sfm(caps, folder, CAM, tmp_path / "recon", SfMConfig(camera_model="OPENCV", max_num_features=2048))
    assert res.status == "ok" and res.n_registered == len(caps)
    again = run_sfm(caps, folder, CAM, tmp_path / "again", SfMConfig(camera_model="OPENCV", max_num_features=2048))
    assert again.camera == res.camera                     # deterministic: the same photographs, the same model
    assert np.array_equal(*(np.array([p.xyz for _, p in sorted(r.reconstruction.points3D.items())])
                            for r in (res, again)))
    err = calibration_error(estimated(res.reconstruction), P4.to_dict(CAM))
    assert err["reprojection_rms_px"] < 2.0 and abs(err["focal_error_pct"]) < 1.0
    # the five-term lens on that model (BROWN): closer to the true lens
    five = five_term(res.reconstruction, tmp_path / "recon" / "database.db", tmp_path / "recon" / "colmap.log")
    err5 = calibration_error(estimated(five), P4.to_dict(CAM))
    assert err5["reprojection_rms_px"] < 0.95 * err["reprojection_rms_px"], (err5, err)     # 0.94 against 1.07 px
    # the factory calibration, held fixed: the model keeps the lens exactly
    res = run_sfm(caps, folder, CAM, tmp_path / "factory", SfMConfig(camera_model="FACTORY", max_num_features=2048),
                  lens=P4.to_dict(CAM))
    assert res.status == "ok" and res.n_registered == len(caps) and res.camera["model"] == "FULL_OPENCV"
    assert calibration_error(res.camera, P4.to_dict(CAM))["reprojection_max_px"] < 1e-3
    # a factory calibration 0.5% and a few px off, refined on the model (FACTORY_REFINED): nearer the true lens
    told = (0.5, 4.0, -3.0)
    off = calibration_error(factory_lens(P4.to_dict(CAM), told), P4.to_dict(CAM))["reprojection_rms_px"]
    res = run_sfm(caps, folder, CAM, tmp_path / "refined", SfMConfig(camera_model="FACTORY_REFINED", factory_error=told,
                                                                     max_num_features=2048), lens=P4.to_dict(CAM))
    assert res.status == "ok" and res.n_registered == len(caps)
    assert calibration_error(res.camera, P4.to_dict(CAM))["reprojection_rms_px"] < 0.5 * off, off


def test_a_diverged_self_calibration_is_recognised():
    from eval.reconstruction.sfm import plausible

    nominal = np.array([771.9, 771.9, 512.0, 384.0, 0.0, 0.0, 0.0, 0.0])
    assert plausible(nominal, np.array([775.2, 773.3, 510.5, 392.4, -0.25, 0.08, 0.0, -0.0006]), 1024)
    assert not plausible(nominal, np.array([2020.0, 2020.0, 512.0, 384.0, -0.2, 0.1, 0.0, 0.0]), 1024)
    assert not plausible(nominal, np.array([775.0, 775.0, 512.0, 384.0, -3.0, 0.1, 0.0, 0.0]), 1024)
    assert not plausible(nominal, np.array([775.0, 775.0, np.nan, 384.0, -0.2, 0.1, 0.0, 0.0]), 1024)


def _synthesized(tmp_path, model="OPENCV", params=(800.0, 800.0, 512.0, 384.0, -0.2, 0.05, 0.0, 0.0)):
    """A pycolmap-synthesized block of 12 views through the true camera `model` `params`, with position priors in
    its database."""
    import pycolmap

    o = pycolmap.SyntheticDatasetOptions()
    o.num_rigs, o.num_frames_per_rig, o.num_points3D = 1, 12, 400
    o.camera_model_id = getattr(pycolmap.CameraModelId, model)
    o.camera_params = list(params)
    o.prior_position = True
    db = pycolmap.Database.open(tmp_path / "database.db")
    try:
        return pycolmap.synthesize_dataset(o, db)
    finally:
        db.close()


def _synthetic_block(tmp_path, nominal):
    """The synthesized block (true camera OPENCV f 800 px, k1 -0.2, k2 0.05), its camera reset to `nominal` as the
    first mapping pass holds it."""
    rec = _synthesized(tmp_path)
    cid = next(iter(rec.cameras))
    cam = rec.cameras[cid]
    cam.params = nominal
    rec.cameras[cid] = cam
    return rec, cid


def test_the_lens_adjustment_finds_the_lens_and_leaves_the_first_model_alone(tmp_path):
    from eval.reconstruction.sfm import adjusted_with_lens

    nominal = [780.0, 780.0, 512.0, 384.0, 0.0, 0.0, 0.0, 0.0]
    first, cid = _synthetic_block(tmp_path, nominal)
    centres = [im.projection_center() for im in first.images.values()]
    adjusted = adjusted_with_lens(first, tmp_path / "database.db", tmp_path / "colmap.log")
    assert adjusted is not None
    np.testing.assert_allclose(adjusted.cameras[cid].params, [800.0, 800.0, 512.0, 384.0, -0.2, 0.05, 0, 0], atol=1e-3)
    np.testing.assert_array_equal(first.cameras[cid].params, nominal)            # a copy was adjusted
    np.testing.assert_array_equal([im.projection_center() for im in first.images.values()], centres)


def test_an_implausible_lens_adjustment_keeps_the_first_model_as_it_was(tmp_path):
    """Started from half the true focal length the adjustment moves it by 100%: rejected, and the first model's
    poses are not the ones that adjustment bent (they were before: the diverged poses stayed)."""
    from eval.reconstruction.sfm import adjusted_with_lens

    nominal = [400.0, 400.0, 512.0, 384.0, 0.0, 0.0, 0.0, 0.0]
    first, cid = _synthetic_block(tmp_path, nominal)
    centres = [im.projection_center() for im in first.images.values()]
    assert adjusted_with_lens(first, tmp_path / "database.db", tmp_path / "colmap.log") is None
    np.testing.assert_array_equal(first.cameras[cid].params, nominal)
    np.testing.assert_array_equal([im.projection_center() for im in first.images.values()], centres)


@pytest.mark.parametrize("mapper", ["incremental", "global"])
def test_the_mappers_hold_the_camera_fixed(mapper):
    """A lens is adjusted on a whole model, never while the block grows (from zhlp's initial pair at 60-60 the
    focal length collapsed from 3,680 to 285 px and 4 of 91 images registered)."""
    import pycolmap

    from eval.reconstruction.sfm import MAPPERS, SfMConfig

    _, popt = MAPPERS[mapper](pycolmap, SfMConfig(camera_model="OPENCV", mapper=mapper))
    if mapper == "incremental":
        flags = (popt.ba_refine_focal_length, popt.ba_refine_principal_point, popt.ba_refine_extra_params)
    else:
        ba = popt.mapper.bundle_adjustment
        flags = (ba.refine_focal_length, ba.refine_principal_point, ba.refine_extra_params)
    assert not any(flags)
    det, free = (MAPPERS[mapper](pycolmap, SfMConfig(mapper=mapper, num_threads=2, deterministic=d, seed=7))[1]
                 for d in (True, False))
    assert (det.num_threads, det.mapper.num_threads, free.num_threads) == (1, 1, 2)
    assert det.random_seed == det.mapper.random_seed == 7


def test_the_five_term_fit_recovers_k3_that_opencv_lacks(tmp_path):
    """A synthesized block whose true camera has k3 (FULL_OPENCV, k4-k6 0), its camera given as the OPENCV terms
    without k3: the five-term refinement lands on the true lens, and the given model is left as it was."""
    import pycolmap

    from eval.reconstruction.brown import folds, frame_shift_px, with_k3
    from eval.reconstruction.sfm import pose_priors

    truth = [800.0, 800.0, 512.0, 384.0, -0.25, 0.1, 0.0005, -0.0003, -0.04, 0.0, 0.0, 0.0]
    rec = _synthesized(tmp_path, "FULL_OPENCV", truth)
    cid, cam = next(iter(rec.cameras.items()))
    given = [805.0, 798.0, 510.0, 386.0, -0.27, 0.13, 0.0, 0.0]
    rec.cameras[cid] = pycolmap.Camera(model="OPENCV", width=cam.width, height=cam.height, params=given, camera_id=cid)
    out = with_k3(rec, pose_priors(tmp_path / "database.db"))
    assert out is not rec and out.cameras[cid].model.name == "FULL_OPENCV"
    got = np.asarray(out.cameras[cid].params)
    assert frame_shift_px(cam.width, cam.height, np.r_[truth[:9]], np.r_[got[:9]]) < 0.1 and not got[9:].any()
    np.testing.assert_array_equal(rec.cameras[cid].params, given)
    assert not folds(1024, 768, np.r_[truth[:9]]) and folds(1024, 768, np.r_[800.0, 800, 512, 384, -0.6, 0, 0, 0, 0])


def test_a_factory_lens_off_in_focal_length_and_centre_is_adjusted_onto_the_lens_its_distortion_kept(tmp_path):
    """FACTORY_REFINED: the block's camera given as a factory calibration 0.5% off in focal length and (4, -3) px off
    in the centre (FULL_OPENCV, k3 and the rest exact): focal length and principal point land on the true lens,
    the distortion is not touched."""
    import pycolmap

    from eval.reconstruction.brown import frame_shift_px
    from eval.reconstruction.calibration import factory_lens
    from eval.reconstruction.sfm import adjusted_with_lens

    truth = [800.0, 800.0, 512.0, 384.0, -0.25, 0.1, 0.0005, -0.0003, -0.04, 0.0, 0.0, 0.0]
    rec = _synthesized(tmp_path, "FULL_OPENCV", truth)
    cid, cam = next(iter(rec.cameras.items()))
    told = factory_lens({"fx": 800.0, "fy": 800.0, "cx": 512.0, "cy": 384.0, "k": truth[4:9]}, (0.5, 4.0, -3.0))
    given = [told["fx"], told["fy"], told["cx"], told["cy"], *told["k"], 0.0, 0.0, 0.0]
    assert frame_shift_px(cam.width, cam.height, np.r_[truth[:9]], np.r_[given[:9]]) > 4.0
    rec.cameras[cid] = pycolmap.Camera(model="FULL_OPENCV", width=cam.width, height=cam.height, params=given,
                                       camera_id=cid)
    out = adjusted_with_lens(rec, tmp_path / "database.db", tmp_path / "colmap.log", distortion=False)
    got = np.asarray(out.cameras[cid].params)
    np.testing.assert_allclose(got[:4], truth[:4], atol=0.05)
    np.testing.assert_array_equal(got[4:], given[4:])
