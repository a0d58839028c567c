"""One bundle adjustment of a whole model with the reported positions as priors, the one all the lens steps use
(eval.reconstruction.sfm's self-calibration and factory refinement, eval.reconstruction.brown's five-term fit).

Seeded and on a stated number of threads: COLMAP's prior adjustment aligns the model to the priors by a RANSAC
whose seed defaults to -1 (a new draw each run), and Ceres sums its residuals in thread order (beyond 50,000 of
them), so the same model adjusted twice came out different in its last digits, and then mapped differently.
"""

from __future__ import annotations

from contextlib import nullcontext


def adjust_with_priors(rec, pose_priors, *, focal: bool = False, centre: bool = False, distortion: bool = False,
                       quiet=nullcontext, threads: int = 1, seed: int = 0) -> None:
    """Bundle-adjust `rec` in place: every registered image, the camera's focal length, principal point and
    distortion free as asked, the reported positions (pycolmap PosePrior list) as priors."""
    import pycolmap

    opts = pycolmap.BundleAdjustmentOptions()
    opts.refine_focal_length, opts.refine_principal_point, opts.refine_extra_params = focal, centre, distortion
    opts.ceres.solver_options.num_threads = threads
    prior = pycolmap.PosePriorBundleAdjustmentOptions()
    prior.alignment_ransac.random_seed = seed
    config = pycolmap.BundleAdjustmentConfig()
    for image_id in rec.reg_image_ids():
        config.add_image(image_id)
    with quiet():
        pycolmap.create_pose_prior_bundle_adjuster(opts, prior, config, pose_priors, rec).solve()
