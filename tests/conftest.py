import pytest


@pytest.fixture(scope="session")
def mini_scene(tmp_path_factory):
    """The built-in mini scene, generated once per test session."""
    from scenes.build import write_scene
    from scenes.catalog import get_spec

    out = tmp_path_factory.mktemp("scenes") / "mini"
    write_scene(get_spec("mini", 0), out)
    return out


@pytest.fixture(scope="session")
def mini_plan(mini_scene):
    """An SGP-G plan of the mini scene (no solver comparison, no wall-clock timings)."""
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig
    from sgpg.route.solver import RouteConfig

    cfg = PlanConfig(GeometryConfig(0.03), proxy="inter", planner="sgpg", route=RouteConfig(iterations=15))
    return plan(mini_scene, cfg), cfg
