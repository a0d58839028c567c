"""Every planner by name: its one-line description, where it stands against the paper, the config
sections it reads and records, and the function that plans (sgpg.planners.context).

The command line's `--planner` choices and help, the sweeps and the README's planner table read this
table; adding a planner is adding a row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from sgpg.errors import InputError
from sgpg.planners.context import Planned, PlannerContext, SelectionConfig
from sgpg.planners.facades import ShareSettings
from sgpg.planners.grids import grid_viewpoints
from sgpg.planners.selection import sgpg_viewpoints, v1_viewpoints
from sgpg.planners.share import share_viewpoints
from sgpg.planners.thinned import GlobalSettings, global_viewpoints

DEFAULT_PLANNER = "sgpg-share"


@dataclass(frozen=True)
class Planner:
    name: str
    description: str                          # one line
    origin: str                               # "paper", "beyond the paper" or "baseline"
    primitives: bool                          # plans on the geometry stage's primitives (SGP-G) or not (grids)
    settings: Callable[[object], object]      # PlanConfig -> the settings run reads, and nothing more
    run: Callable[[PlannerContext, object], Planned]
    recorded: tuple[str, ...] = ()            # its own PlanConfig sections, recorded in plan.json's config


def _selection(cfg) -> SelectionConfig:
    return SelectionConfig(cfg.geometry, cfg.heuristic, cfg.submodular, cfg.alt_ring_deg)


def _share(cfg) -> ShareSettings:
    return ShareSettings(cfg.geometry, cfg.heuristic, cfg.submodular, cfg.alt_ring_deg, cfg.share, cfg.prune)


def _global(cfg) -> GlobalSettings:
    return GlobalSettings(cfg.geometry, cfg.heuristic, cfg.submodular, cfg.alt_ring_deg, cfg.prune,
                          cfg.uniform_per_m2, cfg.max_uniform, cfg.seed)


def _grid(kind: str):
    return lambda ctx, geometry: Planned(grid_viewpoints(kind, ctx.site, ctx.camera, geometry))


PLANNERS: dict[str, Planner] = {p.name: p for p in (
    Planner("sgpg", "the paper's method: polygon and line views (V1), then the submodular selection (V2)", "paper",
            True, _selection, sgpg_viewpoints),
    Planner("sgpg-v1", "the paper's polygon and line views only (its overlap study)", "paper", True, _selection,
            v1_viewpoints),
    Planner("sgpg-global", "sgpg's views less those no sample needs, the view graph kept registrable (experimental)",
            "beyond the paper", True, _global, global_viewpoints, ("prune",)),
    Planner("sgpg-share", "one target grid per facade of coplanar neighbouring polygons, one selection over every "
            "other candidate, stereo partners and a registrable view graph (the default)", "beyond the paper", True,
            _share, share_viewpoints, ("share",)),
    Planner("oblique", "five-direction oblique grid at the GSD's altitude (the paper's field baseline)", "baseline",
            False, lambda cfg: cfg.geometry, _grid("oblique")),
    Planner("nadir", "one downward grid at the GSD's altitude", "baseline", False, lambda cfg: cfg.geometry,
            _grid("nadir")),
)}
NAMES: tuple[str, ...] = tuple(PLANNERS)


def get_planner(name: str) -> Planner:
    if name not in PLANNERS:
        raise InputError(f"unknown planner {name!r}; choose one of {', '.join(NAMES)}")
    return PLANNERS[name]


def planner_help() -> str:
    """The --planner help, one line: every planner and where it stands (planner_table, the README's, has their
    descriptions)."""
    return "planner: " + ", ".join(f"{p.name} ({'default' if p.name == DEFAULT_PLANNER else p.origin})"
                                   for p in PLANNERS.values())


def planner_table() -> str:
    """The planners as a Markdown table (the README's)."""
    rows = ["| planner | what it does | origin |", "| --- | --- | --- |"]
    rows += [f"| `{p.name}` | {p.description} | {p.origin} |" for p in PLANNERS.values()]
    return "\n".join(rows) + "\n"
