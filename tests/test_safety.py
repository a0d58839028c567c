"""The safety margin as a guarantee: conservative SDSM rasterisation, 3D clearance of every plan, and
`sgpg check`."""

import json
import os

import numpy as np
import pytest
import trimesh

from sgpg.geometry.raycast import Raycaster
from sgpg.route.clearance import check_flight, leg_samples
from sgpg.site.rasterise import max_height_grid
from sgpg.site.sdsm import SDSMConfig, build_sdsm


def _parapet_site():
    """A 20 x 20 m flat roof at 10 m with a 0.3 m wide, 1.2 m high parapet wall whose vertices all lie
    away from the 1 m grid corners: corner sampling never sees it."""
    roof = trimesh.creation.box((20, 20, 10))
    roof.apply_translation((0, 0, 5))
    wall = trimesh.creation.box((0.3, 7.0, 1.2))
    wall.apply_translation((3.45, 0.4, 10.6))            # x 3.3..3.6, y -3.1..3.9: between grid lines
    return trimesh.util.concatenate([roof, wall])


def test_rasterisation_catches_a_thin_parapet():
    mesh = _parapet_site()
    exact = build_sdsm(mesh, SDSMConfig(cell_m=1.0, margin_m=2.0), ground_z=0.0)
    paper = build_sdsm(mesh, SDSMConfig(cell_m=1.0, margin_m=2.0, conservative=False), ground_z=0.0)
    assert exact.height.max() == pytest.approx(11.2)
    assert paper.height.max() == pytest.approx(10.0)           # the paper's corner rule misses it
    p = np.array([[3.45, 0.4, 12.5]])                          # 1.3 m above the parapet
    assert exact.inside(p).all() and not paper.inside(p).any()


def test_rasterisation_is_never_below_the_surface():
    rng = np.random.default_rng(3)
    tris = rng.uniform(0, 10, (300, 3, 3))
    origin, cell, shape = np.array([0.0, 0.0]), 0.7, (15, 15)
    grid = max_height_grid(tris, origin, cell, shape, -1.0)
    m = trimesh.Trimesh(tris.reshape(-1, 3), np.arange(900).reshape(-1, 3), process=False)
    pts, _ = trimesh.sample.sample_surface(m, 400_000, seed=0)
    ij = np.floor((pts[:, :2] - origin) / cell).astype(int)
    ok = (ij >= 0).all(axis=1) & (ij[:, 0] < shape[1]) & (ij[:, 1] < shape[0])
    ref = np.full(shape, -1.0)
    np.maximum.at(ref, (ij[ok, 1], ij[ok, 0]), pts[ok, 2])
    assert (ref <= grid + 1e-9).all()
    # and exact: under a tilted plane z = 0.3 x + 0.1 y + 1 each cell's maximum is at its upper-right corner
    big = np.array([[[-1.0, -1.0, 0.0], [30.0, -1.0, 0.0], [-1.0, 30.0, 0.0]]])
    big[..., 2] = 0.3 * big[..., 0] + 0.1 * big[..., 1] + 1.0
    g = max_height_grid(big, origin, cell, shape, -10.0)
    jj, ii = np.mgrid[0:shape[0], 0:shape[1]]
    x1, y1 = (ii + 1) * cell, (jj + 1) * cell
    inside = x1 + y1 <= 29.0
    np.testing.assert_allclose(g[inside], (0.3 * x1 + 0.1 * y1 + 1.0)[inside], atol=1e-9)


@pytest.mark.parametrize("cell", [1.0, 0.5])
def test_points_above_the_safety_surface_keep_the_margin_in_3d(cell):
    mesh = _parapet_site()
    margin = 2.0
    sd = build_sdsm(mesh, SDSMConfig(cell_m=cell, margin_m=margin), ground_z=0.0)
    rng = np.random.default_rng(0)
    xy = rng.uniform(-16, 16, (20_000, 2))
    z = sd.surface(xy) + rng.uniform(0.0, 0.05, len(xy))        # just above the safety surface
    d = Raycaster(mesh).distance(np.c_[xy, z])
    assert d.min() >= margin - 1e-6


def test_leg_samples_every_half_metre():
    a, b = np.array([[0.0, 0, 0], [0, 0, 0]]), np.array([[2.0, 0, 0], [0, 0, 0.2]])
    pts, seg = leg_samples(a, b, 0.5)
    assert seg.tolist() == [0] * 5 + [1] * 2
    np.testing.assert_allclose(pts[:5, 0], [0, 0.5, 1.0, 1.5, 2.0])


def test_every_plan_keeps_its_margin(mini_plan):
    result, cfg = mini_plan
    margin = result.plan["config"]["sdsm"]["margin_m"]
    assert margin == 2.0                                      # mini's inter proxy covers its GT: not raised
    c = check_flight(result.site.raycaster, result.flight, list(range(len(result.viewpoints))), margin)
    assert c.ok and c.min_viewpoint_m >= 2.0 and c.min_leg_m >= 2.0
    assert result.plan["diagnostics"]["clearance"]["ok"] is True


def test_planner_drops_viewpoints_that_break_the_margin(mini_scene, mini_plan, monkeypatch, caplog):
    """A viewpoint that ends up too close (here: moved onto a roof after placement) is dropped and
    reported; the plan that is returned keeps the margin."""
    import sgpg.plan.planner as planner

    result, cfg = mini_plan
    real = planner._viewpoints

    def with_a_bad_view(site, camera, c, diag, seconds, progress):
        vp, geo = real(site, camera, c, diag, seconds, progress)
        pos = vp.position.copy()
        pos[0] = [-5.0, 3.5, 8.5]                         # 0.5 m above the block building's 8 m roof
        from dataclasses import replace
        return replace(vp, position=pos), geo

    monkeypatch.setattr(planner, "_viewpoints", with_a_bad_view)
    r = planner.plan(mini_scene, cfg)
    clearance = r.plan["diagnostics"]["clearance"]
    assert clearance["ok"] and 0 in clearance["dropped_viewpoints"]
    assert len(r.viewpoints) == len(result.viewpoints) - 1
    assert "dropped 1 viewpoints" in caplog.text


def test_check_command_flags_a_tampered_plan(mini_scene, mini_plan, tmp_path, capsys):
    from eval.cli import main
    from sgpg.contract.files import dumps

    run = tmp_path / "run"
    run.mkdir()
    os.symlink(mini_scene, run / "scene")
    result, _ = mini_plan
    (run / "plan.json").write_text(dumps(result.plan))
    assert main(["check", "--run", str(run)]) == 0
    assert "clearance ok" in capsys.readouterr().out
    doc = json.loads((run / "plan.json").read_text())
    vid = doc["route"][3]
    doc["viewpoints"][vid]["position"] = [-5.0, 3.5, 8.7]       # onto the roof
    (run / "plan.json").write_text(json.dumps(doc))
    assert main(["check", "--run", str(run)]) == 1
    out = capsys.readouterr().out
    assert "VIOLATED" in out and f"[{vid}]" in out
