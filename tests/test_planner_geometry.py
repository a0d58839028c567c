import numpy as np
import pytest
import trimesh
from shapely.geometry import Polygon
from shapely.geometry import box as sbox

from scenes import geometry as geo
from sgpg.errors import InputError
from sgpg.geometry.camera import get_camera
from sgpg.geometry.orientation import (
    decompose,
    direction,
    eq1_yaw_pitch,
    world_from_cam,
)
from sgpg.geometry.raycast import Raycaster
from sgpg.primitives.extract import PrimitiveConfig, extract_primitives
from sgpg.primitives.sampling import LINE, POLYGON, SamplingConfig, sample_primitives
from sgpg.primitives.segment import segment
from sgpg.primitives.viewpoints import ViewpointConfig, place_viewpoints
from sgpg.site.sdsm import SDSMConfig, build_sdsm, cell_max_of_corners


def box_on_ground(with_bottom=True, ground_hole=True):
    fp = sbox(-5, -4, 5, 4)
    solid = geo.prism(fp, 0.0, 6.0, bottom=with_bottom)
    ground = sbox(-20, -20, 20, 20)
    if ground_hole:
        ground = ground.difference(fp)
    return trimesh.util.concatenate([solid, geo.cap(ground, 0.0)])


def test_box_on_ground_primitives():
    seg = segment(box_on_ground(), ground_z=0.0)
    assert seg.n_hidden == 2                       # the two bottom triangles
    prims = extract_primitives(seg)
    normals = sorted(tuple(np.round(p.normal, 6)) for p in prims.polygons)
    assert normals == sorted([(0, 0, 1), (0, 0, 1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)])
    assert len(prims.lines) == 12 and not prims.points
    convex = [l for l in prims.lines if l.theta_deg > 180]
    contacts = [l for l in prims.lines if l.theta_deg < 180]
    assert len(convex) == 8 and len(contacts) == 4
    for l in convex:
        assert l.theta_deg == pytest.approx(270.0)
        n1, n2 = l.normals
        np.testing.assert_allclose(l.normal, (n1 + n2) / np.linalg.norm(n1 + n2), atol=1e-9)
    for l in contacts:
        assert l.theta_deg == pytest.approx(90.0)
        assert l.normal[2] == pytest.approx(np.sqrt(0.5))    # half way between ground and wall
        assert abs(l.p0[2]) < 1e-6 and abs(l.p1[2]) < 1e-6
    vertical = [l for l in convex if abs((l.p1 - l.p0)[2]) > 1]
    assert sorted(round(l.length, 6) for l in vertical) == [6.0] * 4


def test_ground_under_box_is_hidden_without_hole():
    from sgpg.primitives.sampling import drop_hidden

    mesh = box_on_ground(with_bottom=False, ground_hole=False)
    prims = extract_primitives(segment(mesh, ground_z=0.0))
    samples = sample_primitives(prims, get_camera("p4rtk_sim"), SamplingConfig(0.005))
    under = (np.abs(samples.position[:, 0]) < 5) & (np.abs(samples.position[:, 1]) < 4) & (samples.position[:, 2] < 1e-6)
    assert under.sum() > 5
    kept, dropped = drop_hidden(samples, Raycaster(mesh))
    assert dropped == under.sum()
    left = (np.abs(kept.position[:, 0]) < 5) & (np.abs(kept.position[:, 1]) < 4) & (kept.position[:, 2] < 1e-6)
    assert not left.any()


def test_gabled_roof_gives_two_slopes_and_a_ridge():
    roof = geo.pitched_roof(0, 0, 12, 8, 0.0, 5.0, 8.0)
    walls = geo.walls(geo.oriented_rect(0, 0, 12, 8, 0.0), 0.0, 5.0)
    seg = segment(trimesh.util.concatenate([roof, walls]), ground_z=0.0)
    prims = extract_primitives(seg)
    slopes = [p for p in prims.polygons if 0.1 < p.normal[2] < 0.99]
    assert len(slopes) == 2
    slope = np.degrees(np.arctan2(3.0, 4.0))
    ridge = [l for l in prims.lines if set(l.regions) == {slopes[0].region, slopes[1].region}]
    assert len(ridge) == 1
    assert ridge[0].length == pytest.approx(12.0)
    assert ridge[0].theta_deg == pytest.approx(180 + 2 * slope, abs=1e-6)
    np.testing.assert_allclose(ridge[0].normal, [0, 0, 1], atol=1e-9)
    assert ridge[0].p0[2] == pytest.approx(8.0)


def test_courtyard_keeps_its_hole():
    yard = Polygon([(0, 0), (30, 0), (30, 20), (0, 20)], [[(10, 5), (10, 15), (20, 15), (20, 5)]])
    seg = segment(geo.prism(yard, 0, 10), ground_z=0.0)
    prims = extract_primitives(seg)
    roof = [p for p in prims.polygons if p.normal[2] > 0.99]
    assert len(roof) == 1 and len(roof[0].polygon.interiors) == 1
    assert roof[0].area == pytest.approx(600 - 100)


def test_tree_blob_becomes_points():
    crown = geo.blob(np.array([0.0, 0.0, 6.0]), np.array([2.5, 2.5, 2.2]), np.random.default_rng(1))
    ground = geo.cap(sbox(-10, -10, 10, 10), 0.0)
    prims = extract_primitives(segment(trimesh.util.concatenate([crown, ground]), ground_z=0.0))
    assert len(prims.polygons) == 1                   # the ground
    assert len(prims.points) >= 20
    area = sum(p.area for p in prims.points)
    assert area == pytest.approx(crown.area, rel=1e-6)
    # point normals point away from the crown centre
    for p in prims.points:
        assert (p.position - [0, 0, 6]) @ p.normal > 0


def test_degenerate_region_is_reported_not_crashed():
    seg = segment(box_on_ground(), ground_z=0.0)
    prims = extract_primitives(seg, PrimitiveConfig(point_max_m2=0.1, min_polygon_m2=1e6))
    assert not prims.polygons and len(prims.skipped) == seg.n_regions


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eq1_axis_is_minus_normal_and_roll_zero(seed):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(500, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.vstack([normals, [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, -1, 0]]])
    for n in normals:
        yaw, pitch = eq1_yaw_pitch(n)
        assert -np.pi < yaw <= np.pi
        np.testing.assert_allclose(direction(yaw, pitch), -n, atol=1e-6)
        R = world_from_cam(yaw, pitch)
        _, _, roll = decompose(R)
        assert abs(roll) < 1e-9
        assert abs(R[2, 0]) < 1e-12                   # the image x axis is level
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


def test_eq1_equals_the_closed_form_heading_and_pitch():
    """place_viewpoints uses yaw_pitch_of on all views at once; it must agree with Eq. 1, including
    straight-down and straight-up sights, where the heading comes from the primitive's u axis."""
    from sgpg.geometry.orientation import yaw_pitch_of

    rng = np.random.default_rng(7)
    normals = rng.normal(size=(400, 3))
    normals = np.vstack([normals / np.linalg.norm(normals, axis=1, keepdims=True), [[0, 0, 1], [0, 0, -1]] * 3])
    nadir_yaw = rng.uniform(-np.pi, np.pi, len(normals))
    yaw, pitch = yaw_pitch_of(-normals, nadir_yaw=nadir_yaw)
    for n, y0, y, p in zip(normals, nadir_yaw, yaw, pitch):
        ye, pe = eq1_yaw_pitch(n, nadir_yaw=float(y0))
        assert pe == pytest.approx(p, abs=1e-9)
        assert np.cos(ye - y) == pytest.approx(1.0, abs=1e-9)        # same heading (mod 2 pi)


def test_heading_convention():
    # looking east: heading +90 (clockwise from north); looking down: pitch -90
    yaw, pitch = eq1_yaw_pitch(np.array([-1.0, 0.0, 0.0]))
    assert np.degrees(yaw) == pytest.approx(90.0) and pitch == pytest.approx(0.0)
    yaw, pitch = eq1_yaw_pitch(np.array([0.0, 0.0, 1.0]))
    assert np.degrees(pitch) == pytest.approx(-90.0)


def test_sdsm_cell_rule_by_hand():
    corners = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 9.0]])
    np.testing.assert_array_equal(cell_max_of_corners(corners), [[4, 5], [7, 9]])


def test_sdsm_of_a_box_and_segment_clearance():
    mesh = box_on_ground()
    sd = build_sdsm(mesh, SDSMConfig(cell_m=1.0, margin_m=2.0), ground_z=0.0)
    assert sd.height.max() == pytest.approx(6.0)
    assert sd.inside(np.array([[0.0, 0.0, 7.0]]))[0]              # within the 2 m margin over the roof
    assert not sd.inside(np.array([[0.0, 0.0, 8.5]]))[0]
    assert sd.inside(np.array([[6.5, 0.0, 3.0]]))[0]               # 1.5 m beside the wall
    assert not sd.inside(np.array([[9.0, 0.0, 3.0]]))[0]
    through = sd.segments_clear(np.array([[-15.0, 0, 4]]), np.array([[15.0, 0, 4]]))
    over = sd.segments_clear(np.array([[-15.0, 0, 10]]), np.array([[15.0, 0, 10]]))
    assert not through[0] and over[0]
    # a leg that only clips a corner cell is still caught by the half-cell sampling
    corner = sd.segments_clear(np.array([[-8.0, -8.0, 4]]), np.array([[-4.0, 0.0, 4]]))
    assert not corner[0]


def _plan_box(gsd=0.02):
    mesh = box_on_ground()
    rc = Raycaster(mesh)
    sd = build_sdsm(mesh, ground_z=0.0, raycaster=rc)
    prims = extract_primitives(segment(mesh, ground_z=0.0))
    cam = get_camera("p4rtk_sim")
    samples = sample_primitives(prims, cam, SamplingConfig(gsd))
    return mesh, rc, sd, cam, samples


def test_viewpoints_clear_and_outside():
    mesh, rc, sd, cam, samples = _plan_box()
    vp = place_viewpoints(samples, cam, sd, rc, ViewpointConfig(0.02))
    assert len(vp) + len(vp.unplaceable) == len(samples)
    assert not sd.inside(vp.position).any()
    assert rc.segments_clear(vp.target + vp.normal * 1e-3, vp.position, skip_start=0.05).all()
    d = cam.distance_for_gsd(0.02)
    np.testing.assert_allclose(np.linalg.norm(vp.position - vp.target, axis=1), d, rtol=1e-9)
    unadj = ~vp.adjusted
    np.testing.assert_allclose(vp.directions[unadj], -vp.normal[unadj], atol=1e-6)


def test_viewpoint_pushed_into_wall_is_moved_out():
    mesh, rc, sd, cam, samples = _plan_box()
    # a ground target 0.5 m from the box wall: straight up would be within the margin of the 6 m roof
    # at GSD 0.8 cm (d = 6.2 m); and a target at the wall foot sees its viewpoint hit the ground margin
    from sgpg.primitives.sampling import Samples
    t = Samples(np.array([[5.5, 0.0, 0.0], [5.0, 0.0, 0.5]]), np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),
                np.ones(2), np.zeros(2, int), np.zeros(2, int), np.tile([1.0, 0, 0], (2, 1)))
    vp = place_viewpoints(t, cam, sd, rc, ViewpointConfig(0.008, min_height_m=0.0))
    assert len(vp) == 2 and vp.adjusted.all()
    assert not sd.inside(vp.position).any()
    assert rc.segments_clear(vp.target + vp.normal * 1e-3, vp.position, skip_start=0.05).all()
    assert vp.position[0, 0] > 5.5          # tilted away from the wall


def test_unplaceable_targets_are_reported():
    mesh, rc, sd, cam, samples = _plan_box()
    from sgpg.primitives.sampling import Samples
    # a target facing straight down at 0.5 m: every candidate is under ground or beyond the gimbal range
    t = Samples(np.array([[12.0, 12.0, 0.5]]), np.array([[0.0, 0.0, -1.0]]), np.ones(1), np.zeros(1, int),
                np.zeros(1, int), np.array([[1.0, 0, 0]]))
    vp = place_viewpoints(t, cam, sd, rc, ViewpointConfig(0.02))
    assert len(vp) == 0 and vp.unplaceable.tolist() == [0]


def test_bad_inputs():
    with pytest.raises(InputError, match="altitude limit"):
        mesh, rc, sd, cam, samples = _plan_box()
        place_viewpoints(samples, cam, sd, rc, ViewpointConfig(0.2, max_altitude_m=120))
    down_only = geo.cap(sbox(-5, -5, 5, 5), 0.0, up=False)
    with pytest.raises(InputError, match="no visible faces"):
        segment(down_only, ground_z=0.0)
    with pytest.raises(InputError, match="GSD"):
        SamplingConfig(0.0)
    with pytest.raises(InputError, match="overlap"):
        SamplingConfig(0.02, forward=1.0)


def test_sampling_spacing_follows_overlap():
    mesh, rc, sd, cam, samples = _plan_box()
    su, sv = SamplingConfig(0.02, 0.6, 0.5).spacing(cam)
    assert su == pytest.approx(0.4 * 1024 * 0.02) and sv == pytest.approx(0.5 * 768 * 0.02)
    roof = samples.position[(samples.kind == POLYGON) & (np.abs(samples.position[:, 2] - 6) < 1e-9)]
    assert len(roof) >= 1
    lines = samples.kind == LINE
    assert lines.sum() >= 12
    # polygon areas are shared out exactly
    prims = extract_primitives(segment(mesh, ground_z=0.0))
    total = sum(p.area for p in prims.polygons)
    assert samples.area[samples.kind == POLYGON].sum() == pytest.approx(total)


def test_no_view_below_the_minimum_height():
    """Views along the normal of a wall's foot would stand a metre above the ground: they are tilted up the cone
    to the minimum height, or their targets are reported; 0 keeps the paper's placement."""
    mesh, rc, sd, cam, samples = _plan_box()
    paper = place_viewpoints(samples, cam, sd, rc, ViewpointConfig(0.02, min_height_m=0.0))
    assert (paper.position[:, 2] < 5.0).any() and len(paper.too_low) == 0
    vp = place_viewpoints(samples, cam, sd, rc, ViewpointConfig(0.02, min_height_m=5.0))
    assert vp.position[:, 2].min() >= 5.0 - 1e-9
    low_in_paper = paper.sample[~paper.adjusted & (paper.position[:, 2] < 5.0)]
    assert len(low_in_paper) and np.isin(low_in_paper, vp.too_low).all()
    assert len(vp) + len(vp.unplaceable) == len(samples)
    assert vp.adjusted[np.isin(vp.sample, vp.too_low)].all()        # every raised view was moved, none left low
    assert np.isin(vp.lost_to_height, vp.unplaceable).all() and np.isin(vp.lost_to_height, vp.too_low).all()
    assert not np.isin(vp.lost_to_height, paper.unplaceable).any()   # a loss the limit caused, not one it found
