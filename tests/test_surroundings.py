"""The world beyond the site: ground to the horizon, context buildings clear of everything the plan flies,
and nothing of it scored."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from sim.surroundings import CLEAR_M, RADIUS_M, SurroundingsConfig, surroundings_mesh, write_surroundings


def test_ground_reaches_the_horizon_and_the_context_keeps_clear(tmp_path):
    site = np.array([[-20.0, -20.0], [20.0, 20.0]])
    flight = np.array([[-45.0, -30.0], [35.0, 50.0]])
    paths = write_surroundings(tmp_path, SurroundingsConfig(), site, flight, 2.0, built_in=True)
    assert [p.name for p in paths] == ["surround_ground.obj", "surround_context.obj"]
    ground = trimesh.load(paths[0], force="mesh", process=False)
    assert ground.bounds[1][0] - ground.bounds[0][0] == pytest.approx(2 * RADIUS_M)
    assert ground.vertices[:, 2].max() == pytest.approx(1.95)              # under the scene's own ground
    ctx = trimesh.load(paths[1], force="mesh", process=False)
    c = ctx.triangles_center
    inside = ((c[:, :2] > flight[0] - CLEAR_M + 1e-6) & (c[:, :2] < flight[1] + CLEAR_M - 1e-6)).all(axis=1)
    assert len(ctx.faces) > 100 and not inside.any()
    # a view from the site's edge toward the horizon meets the ground within the plane, not the void
    from sgpg.geometry.raycast import Raycaster

    d = np.array([[0.0, -np.cos(np.radians(2)), -np.sin(np.radians(2))]])
    t, _ = Raycaster(surroundings_mesh(paths)).cast(np.array([[0.0, -19.0, 30.0]]), d)
    assert np.isfinite(t[0])
    assert write_surroundings(tmp_path / "x", SurroundingsConfig(kind="none"), site, flight, 0.0, True) == []
    only = write_surroundings(tmp_path / "y", SurroundingsConfig(), site, flight, 0.0, built_in=False)
    assert [p.name for p in only] == ["surround_ground.obj"]                 # an imported site: ground only


def test_what_is_reconstructed_off_the_site_is_not_scored():
    from eval.scoring.metrics import on_site

    class Scene:
        raw = {"bounds": {"min": [-20, -20, 0], "max": [20, 20, 10]}}

    pts = np.array([[0.0, 0.0, 1.0], [20.4, 0.0, 0.0], [21.0, 0.0, 0.0], [0.0, -40.0, 0.0]])
    assert on_site(pts, Scene()).tolist() == [True, True, False, False]
