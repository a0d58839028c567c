"""The docs say what the code and the stored results say: the README's planner table is the registry's,
docs/RESULTS.md is what bench/results_page.py makes of bench/results/, and the README stays short."""

import re
from pathlib import Path

from bench import results_page
from sgpg.planners.registry import planner_table

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_the_readme_is_for_users_and_short():
    assert len(README.splitlines()) <= 200
    assert README.splitlines()[3:5] == ["make demo    # set up .venv (and system libraries), then run the main job on the "
                                        "built-in `mini` scene",
                                        "make test    # same set-up, then the tests: the fast tier, then the heavy one "
                                        "(SfM, flights, the end-to-end run)"]


def test_the_readmes_planner_table_is_the_registry():
    block = re.search(r"<!-- planners -->\n(.*?)<!-- /planners -->", README, re.S).group(1)
    assert block == planner_table()


def test_the_results_page_is_generated_from_the_stored_results():
    assert (ROOT / "docs" / "RESULTS.md").read_text() == results_page.page(), \
        "docs/RESULTS.md is stale: run python -m bench.results_page"


def test_the_readmes_links_exist():
    for target in re.findall(r"\]\(([^)#]+)\)", README):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target
