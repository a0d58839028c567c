"""One stereo pair's depth (eval.reconstruction.pair_stereo) on a textured ground plane seen by two pinhole
cameras: the depths come out right for a level pair, a pair at two heights (the baseline leaving the image
plane, where cv2.stereoRectify's alpha=1 fit shrank the focal length to under a third and the pair was
dropped) and a pair turned about the vertical; the whole disparity span is searched, to the canvas's edge."""

import cv2
import numpy as np
import pytest

from eval.reconstruction.dense import DenseConfig
from eval.reconstruction.pair_stereo import pair_depth, rectify, rectifying_rotation
from sgpg.errors import InputError

W, H, F = 640, 480, 560.0
K = np.array([[F, 0, (W - 1) / 2], [0, F, (H - 1) / 2], [0, 0, 1.0]])
HALF = 60.0                                        # the textured plane z = 0 spans [-HALF, HALF]^2 m
TEX = 2048


def _texture(seed=0):
    rng = np.random.default_rng(seed)
    base = rng.random((TEX // 4, TEX // 4)).astype(np.float32)
    fine = rng.random((TEX, TEX)).astype(np.float32)
    img = cv2.resize(base, (TEX, TEX), interpolation=cv2.INTER_CUBIC) * 0.6 + cv2.GaussianBlur(fine, (5, 5), 0) * 0.4
    return np.clip(img * 255, 1, 255).astype(np.uint8)


def _pose(centre, yaw_deg=0.0):
    """cam_from_world (3, 4) of a camera at `centre` looking straight down, turned by yaw about the vertical."""
    a = np.radians(yaw_deg)
    down = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])      # x east, y south, z down
    turn = np.array([[np.cos(a), np.sin(a), 0], [-np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    R = turn @ down
    return np.hstack([R, (-R @ np.asarray(centre, float)).reshape(3, 1)])


def _render(P, tex):
    """The plane's image and true depth from camera P."""
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(K).T @ P[:, :3]     # world directions
    c = -P[:, :3].T @ P[:, 3]
    t = -c[2] / rays[..., 2]
    X = c + t[..., None] * rays
    mx = ((X[..., 0] + HALF) / (2 * HALF) * TEX).astype(np.float32)
    my = ((X[..., 1] + HALF) / (2 * HALF) * TEX).astype(np.float32)
    img = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    depth = (X - c) @ P[2, :3]                                                        # along the optical axis
    return img, depth


def _sparse(P, rng):
    """Sparse ground points the reference sees."""
    pts = np.c_[rng.uniform(-HALF, HALF, (4000, 2)), np.zeros(4000)]
    q = (pts @ P[:, :3].T + P[:, 3]) @ K.T
    uv = q[:, :2] / q[:, 2:]
    return pts[(uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)]


@pytest.mark.parametrize("second, yaw", [((14.0, 0.0, 40.0), 0.0), ((14.0, 0.0, 44.0), 0.0),
                                         ((0.0, 14.0, 40.0), 90.0)],
                         ids=["level", "two heights", "turned"])
def test_pair_depth_recovers_the_plane(second, yaw):
    tex = _texture()
    P_i, P_j = _pose((0.0, 0.0, 40.0)), _pose(second, yaw)
    img_i, truth = _render(P_i, tex)
    img_j, _ = _render(P_j, tex)
    d = pair_depth(P_i, P_j, img_i, img_j, K, DenseConfig(), _sparse(P_i, np.random.default_rng(1)))
    ok = np.isfinite(d)
    assert ok.mean() > 0.5                          # most of the reference, which the neighbour largely sees
    err = np.abs(d[ok] - truth[ok]) / truth[ok]
    assert np.median(err) < 0.002 and np.percentile(err, 95) < 0.01


def test_the_two_heights_pair_keeps_its_focal_length():
    P_i, P_j = _pose((0.0, 0.0, 40.0)), _pose((14.0, 0.0, 44.0))
    rot = rectifying_rotation(P_i, P_j)
    rect, dmin, dmax = rectify(rot, P_i, P_j, K, W, H, 30.0, 60.0)
    assert rect.f == pytest.approx(F)
    assert (dmin, dmax) == pytest.approx((F * rect.baseline / 60.0, F * rect.baseline / 30.0))
    R, T = P_j[:, :3] @ P_i[:, :3].T, P_j[:, 3] - P_j[:, :3] @ P_i[:, :3].T @ P_i[:, 3]
    P1 = cv2.stereoRectify(K, np.zeros(5), K, np.zeros(5), (W, H), R, T.reshape(3, 1), alpha=1,
                           flags=cv2.CALIB_ZERO_DISPARITY)[2]
    assert P1[0, 0] < 0.8 * F                       # what cv2.stereoRectify's fit of both images gave


def test_a_baseline_along_the_optical_axis_is_refused():
    assert rectifying_rotation(_pose((0.0, 0.0, 40.0)), _pose((0.5, 0.0, 30.0))) is None


@pytest.mark.parametrize("field, value", [("max_disparities", 500), ("max_disparities", 0), ("span_margin", -0.1),
                                          ("span_margin", 1.0)])
def test_bad_disparity_ranges_are_refused(field, value):
    with pytest.raises(InputError, match=field):
        DenseConfig(**{field: value})


def test_a_wide_span_is_searched_whole_and_the_canvas_edge_is_matched():
    """A low pair over the plane with sparse points also 10 m below it (the span a sunken yard adds), so the plane
    is the near end of disparities 115-240 px. The whole span is searched; a range cut at 64 from its far end
    loses the plane, as the real camera's wide pairs lost their roofs; and the canvas's first
    columns match too (SGBM leaves its first lo + n columns unmatched; they fall on the padding)."""
    tex = _texture(2)
    P_i, P_j = _pose((0.0, 0.0, 25.0)), _pose((9.0, 0.0, 25.0))
    img_i, truth = _render(P_i, tex)
    img_j, _ = _render(P_j, tex)
    X = _sparse(P_i, np.random.default_rng(3))
    X = np.vstack([X, X - [0, 0, 10.0]])
    whole = pair_depth(P_i, P_j, img_i, img_j, K, DenseConfig(), X)
    cut = pair_depth(P_i, P_j, img_i, img_j, K, DenseConfig(max_disparities=64), X)
    good = lambda d: np.isfinite(d) & (np.abs(d - truth) < 0.01 * truth)
    first = int(np.ceil(F * 9.0 / 25.0)) + 3       # the reference's first column the neighbour sees
    assert good(whole)[:, first:].mean() > 0.9
    assert good(whole)[:, first:first + 20].mean() > 0.8
    assert good(cut).mean() < 0.01

