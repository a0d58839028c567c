import pytest


@pytest.fixture(scope="session")
def mini_scene(tmp_path_factory):
    """The built-in mini scene, generated once per test session."""
    from scenes.build import write_scene
    from scenes.catalog import get_spec

    out = tmp_path_factory.mktemp("scenes") / "mini"
    write_scene(get_spec("mini", 0), out)
    return out
