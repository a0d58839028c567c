import numpy as np

from eval.reconstruction.voxels import VoxelFusion, voxel_means


def test_chunked_fusion_gives_the_one_pass_centroids():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-3, 3, (60_000, 3))
    cols = rng.uniform(0, 1, (60_000, 3))
    whole, whole_c, whole_w = voxel_means(pts, 0.25, cols)
    fusion = VoxelFusion(0.25, chunk=7_000)
    for k in range(0, len(pts), 2_500):
        fusion.add(pts[k:k + 2_500], cols[k:k + 2_500])
    got, got_c = fusion.result()
    a, b = np.lexsort(whole.T), np.lexsort(got.T)
    np.testing.assert_allclose(got[b], whole[a], atol=1e-12)
    np.testing.assert_allclose(got_c[b], whole_c[a], atol=1e-12)
    assert whole_w.sum() == len(pts) and len(got) == len(whole) < len(pts)


def test_centroids_stay_in_their_voxel_and_weights_count():
    pts = np.array([[0.01, 0.01, 0.0], [0.03, 0.04, 0.0], [0.3, 0.0, 0.0]])
    c, _, w = voxel_means(pts, 0.05, weights=np.array([1.0, 3.0, 2.0]))
    order = np.argsort(c[:, 0])
    np.testing.assert_allclose(c[order][0], [0.025, 0.0325, 0.0])
    assert list(w[order]) == [4.0, 2.0]
    assert voxel_means(np.zeros((0, 3)), 0.1)[0].shape == (0, 3)


def test_shared_point_counts_equal_the_set_intersections():
    from eval.reconstruction.dense import _shared_points

    rng = np.random.default_rng(3)
    obs = [np.unique(rng.integers(0, 400, rng.integers(0, 120))) for _ in range(40)] + [np.zeros(0, np.int64)]
    shared = _shared_points(obs).toarray()
    want = np.array([[len(set(a) & set(b)) for b in obs] for a in obs])
    np.testing.assert_array_equal(shared, want)
