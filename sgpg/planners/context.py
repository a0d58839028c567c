"""What a planner is given and what it gives back.

A planner is a function `run(ctx, settings) -> Planned`: from the site, the camera and (for the SGP-G
planners) the geometry stage's primitives and candidates, with only the settings it reads, to its
viewpoints and its own diagnostics. It writes nothing and shares no state with the other planners;
`sgpg.planners.registry` lists them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from sgpg.geometry.camera import Camera
from sgpg.primitives.candidates import Geometry, GeometryConfig
from sgpg.primitives.viewpoints import Viewpoints
from sgpg.reconstructability.heuristic import HeuristicConfig, reach_m
from sgpg.reconstructability.submodular import SubmodularConfig
from sgpg.site.build import Site


@dataclass(frozen=True)
class SelectionConfig:
    """The settings every SGP-G selection reads (V1, V2 and the tilted alternatives)."""

    geometry: GeometryConfig
    heuristic: HeuristicConfig
    submodular: SubmodularConfig
    alt_ring_deg: float


@dataclass(frozen=True)
class PlannerContext:
    site: Site
    camera: Camera
    geometry: Geometry | None                         # the SGP-G planners' primitives and candidates
    step: Callable[[str], None] = lambda label: None  # called as each sub-step starts (progress)


@dataclass
class Planned:
    viewpoints: Viewpoints
    diagnostics: dict = field(default_factory=dict)


def dmax(camera: Camera, cfg: SelectionConfig) -> float:
    """The largest view distance H counts for the selection's GSD."""
    return reach_m(camera, cfg.geometry.gsd_m, cfg.heuristic)
