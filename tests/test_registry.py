"""The planner registry: one table that the config, the command line and the planners agree on, and
planners that see only their own settings and return their diagnostics."""

import contextlib
import dataclasses
import io

import pytest

from sgpg.errors import InputError
from sgpg.plan.planner import PlanConfig
from sgpg.planners.context import Planned, PlannerContext
from sgpg.planners.registry import NAMES, PLANNERS, get_planner, planner_table
from sgpg.primitives.candidates import GeometryConfig, run_geometry
from sgpg.primitives.sampling import POINT
from sgpg.site.build import load_scene_proxy


def test_the_config_and_the_command_line_offer_exactly_the_registry():
    from eval.cli.parser import build_parser

    field = {f.name: f for f in dataclasses.fields(PlanConfig)}["planner"]
    assert tuple(field.metadata["choices"]) == NAMES
    assert PlanConfig().planner in PLANNERS
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        build_parser().parse_args(["plan", "--help"])
    helptext = " ".join(out.getvalue().split())
    for name in NAMES:
        assert name in helptext


def test_an_unknown_planner_is_refused_with_the_names():
    with pytest.raises(InputError, match="sgpg-share"):
        PlanConfig(planner="sgpg-best")
    with pytest.raises(InputError, match="unknown planner"):
        get_planner("grid")


def test_every_planner_reads_only_its_own_settings():
    cfg = PlanConfig()
    for p in PLANNERS.values():
        settings = p.settings(cfg)
        names = {f.name for f in dataclasses.fields(settings)}
        assert not names & {"route", "uav", "battery", "camera", "proxy", "ablate_views"}, p.name
        for section in p.recorded:
            assert section in names, (p.name, section)


def test_the_table_has_one_row_per_planner():
    rows = planner_table().strip().splitlines()[2:]
    assert [r.split("`")[1] for r in rows] == list(NAMES)


@pytest.mark.parametrize("name", ["sgpg", "sgpg-v1"])
def test_a_planner_returns_its_diagnostics_and_writes_nothing_shared(mini_scene, name):
    cfg = PlanConfig(GeometryConfig(0.05), planner=name)
    from sgpg.geometry.camera import get_camera
    from sgpg.site.build import build_site

    mesh, ground_z = load_scene_proxy(mini_scene, cfg.proxy)
    site = build_site(mesh, cfg.geometry.sdsm, ground_z)
    camera = get_camera(cfg.camera)
    geo = run_geometry(site.mesh, camera, cfg.geometry, site.ground_z, site=site)
    p = get_planner(name)
    out = p.run(PlannerContext(site, camera, geo), p.settings(cfg))
    assert isinstance(out, Planned) and len(out.viewpoints) > 0
    if name == "sgpg":
        assert out.diagnostics["submodular"]["selected"] >= 0 and "line_theta_range_deg" in out.diagnostics
        assert len(out.viewpoints) >= (geo.viewpoints.kind != POINT).sum()
    else:
        assert out.diagnostics == {}
