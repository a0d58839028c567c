"""Tolerances and physical constants, in one place, used as defaults elsewhere (SI units)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    merge_m: float = 1e-6          # vertices closer than this are merged
    area_m2: float = 1e-10         # faces with less area are degenerate
    angle_rad: float = 1e-9        # numerical slack for angle comparisons
    roll_rad: float = 1e-6         # |roll| above this means yaw/pitch were decomposed wrongly


TOL = Tolerances()

GRAVITY = 9.80665                  # m/s^2, standard gravity
AIR_DENSITY = 1.225                # kg/m^3, ISA sea level, 15 C (the paper assumes it constant below 300 m)

# Plausible extent of a site in metres. A proxy outside this range probably uses other units.
MIN_SCENE_EXTENT_M = 1.0
MAX_SCENE_EXTENT_M = 20_000.0

# Planners. "sgpg-v1" is the setting of the paper's overlap experiment (Sec. 4.2, Table 2): polygon and
# line viewpoints at the asked overlap only, without the extra line views or the submodular point views,
# so that the reconstructable share shows what the overlap alone achieves.
# "sgpg-global" goes beyond the paper: SGP-G's views thinned by one reverse pass over all of them (sgpg.planners.reverse_pass).
# "sgpg-share" goes beyond the paper: polygon targets shared over facades of coplanar neighbours, then one
# selection over every other candidate (sgpg.planners.facades, sgpg.planners.selection.share_viewpoints).
PROXIES = ("box", "coarse", "inter")

DEFAULT_MARGIN_M = 2.0             # the safety margin around the proxy (the paper's SDSM margin)
MAX_ALTITUDE_M = 120.0             # altitude limit above the ground (a common regulatory ceiling)
# The lowest photo stop above the ground: a barometer drifts a metre or two over a sortie and a GNSS height
# errs as much, people, cars and vans stand 2-3 m tall and none of them are in the proxy; 5 m keeps a stop
# over them with that error (lower it only over a closed site: --min-height)
MIN_HEIGHT_M = 5.0
MAX_OVERLAP = 0.9                  # higher overlaps are refused unless forced (the work grows as 1 / (1 - f)^2)
MAX_TARGETS = 250_000              # planning work limit: estimated targets (forced with --force)
MAX_GRID_CELLS = 40_000_000        # SDSM / height-map cells (forced with --force)
