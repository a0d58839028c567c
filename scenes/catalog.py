"""Built-in procedural scenes. Each generator is deterministic in its seed.

- mini: two buildings and a tree on 40 x 40 m, for CI;
- zhlp: three regular buildings with a dome and tanks (the paper's Zhlp, for overlap sweeps);
- town: gabled and hipped houses, an L-shaped block, a tower, a bridge over a river, trees;
- school: a courtyard building, a block suspended on pillars, a repeated-texture sports court;
- campus: a generator parameterised by area (up to 225,000 m^2), for planning benchmarks.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from shapely.geometry import Point, Polygon, box

from scenes import objects as ob
from scenes.model import SceneSpec
from sgpg.errors import InputError


def _scatter_trees(spec: SceneSpec, rng: np.random.Generator, n: int, margin: float = 3.5,
                   subdivisions: int = 3) -> None:
    """Place n trees at random free spots (away from objects and the ground's edge)."""
    xmin, ymin, xmax, ymax = spec.bounds
    taken = [o.footprint.buffer(margin) for o in spec.objects]
    placed, tries = 0, 0
    while placed < n and tries < 200 * n:
        tries += 1
        x, y = rng.uniform(xmin + 4, xmax - 4), rng.uniform(ymin + 4, ymax - 4)
        p = Point(x, y)
        if any(t.contains(p) for t in taken):
            continue
        r = rng.uniform(1.8, 3.2)
        t = ob.tree(f"tree_{placed:03d}", x, y, rng, height=rng.uniform(6.0, 11.0), crown_radius=r,
                    subdivisions=subdivisions)
        spec.objects.append(t)
        taken.append(t.footprint.buffer(margin))
        placed += 1


def mini(seed: int = 0) -> SceneSpec:
    rng = np.random.default_rng(seed)
    s = SceneSpec("mini", seed, (30.5297, 114.3581, 40.0), (-20.0, -20.0, 20.0, 20.0), tile_m=40.0)
    b1 = ob.flat_building("block", box(-11, -1, 1, 8), 8.0, "facade_plaster", parapet=0.8)
    ob.add_box(b1, -7.5, 4.5, 2.0, 1.5, 1.2)
    s.objects += [b1, ob.pitched_building("house", 9.0, -8.0, 9.0, 6.0, 0.0, 4.5, 7.0)]
    s.objects.append(ob.tree("tree_000", 10.0, 9.0, rng, height=7.0, crown_radius=2.2))
    s.ground_zones = [(box(-20, -20, 20, -15.5), "asphalt"), (box(-13, -3, 3, 10), "paving")]
    return s


def zhlp(seed: int = 0) -> SceneSpec:
    rng = np.random.default_rng(seed)
    s = SceneSpec("zhlp", seed, (30.5402, 114.3612, 35.0), (-40.0, -35.0, 40.0, 35.0))
    z1 = ob.flat_building("slab_west", box(-34, 6, -4, 18), 15.0, "facade_concrete", parapet=1.0)
    ob.add_dome(z1, -26.0, 12.0, 3.0)
    z2 = ob.flat_building("slab_east", box(6, 8, 30, 22), 12.0, "facade_brick", parapet=1.0)
    ob.add_tank(z2, 24.0, 15.0, 1.8, 3.0)
    z3 = ob.flat_building("tower", box(-7, -25, 7, -11), 24.0, "facade_plaster", parapet=1.0)
    ob.add_tank(z3, 3.0, -15.0, 1.5, 2.5)
    ob.add_box(z3, -3.0, -20.0, 3.0, 4.0, 2.6, "concrete")
    s.objects += [z1, z2, z3]
    s.ground_zones = [(box(-40, -5, 40, 1), "asphalt"), (box(-12, -30, 12, -6), "paving"),
                      (box(-36, 3, 33, 25), "paving")]
    _scatter_trees(s, rng, 2)
    return s


def town(seed: int = 0) -> SceneSpec:
    rng = np.random.default_rng(seed)
    s = SceneSpec("town", seed, (47.3769, 8.5417, 410.0), (-50.0, -50.0, 50.0, 50.0))
    river = box(-50, -4, 50, 4)
    s.ground_zones = [(box(-50, 8, 50, 14), "asphalt"), (box(-4, -50, 2, 50), "asphalt"), (river, "water")]
    s.objects += [
        ob.pitched_building("house_a", -38.0, 30.0, 12.0, 8.0, 0.0, 6.0, 9.5),
        ob.pitched_building("house_b", -22.0, 34.0, 10.0, 7.0, 90.0, 5.0, 8.0, roof="roof_slate"),
        ob.pitched_building("house_c", 14.0, 32.0, 14.0, 9.0, 15.0, 7.0, 11.0, hip=3.0),
        ob.pitched_building("house_d", 36.0, -30.0, 11.0, 8.0, -20.0, 5.5, 8.5, hip=2.5, roof="roof_slate"),
        ob.pitched_building("house_e", -36.0, -34.0, 9.0, 7.0, 30.0, 4.5, 7.5),
    ]
    l_block = ob.flat_building("l_block", Polygon([(-32, -22), (-10, -22), (-10, -12), (-22, -12), (-22, -6),
                                                    (-32, -6)]), 14.0, "facade_concrete", parapet=0.8)
    ob.add_box(l_block, -27.0, -16.0, 3.0, 2.0, 1.5)
    tower = ob.flat_building("tower", box(10, -26, 22, -14), 30.0, "facade_plaster", parapet=1.0)
    ob.add_tank(tower, 18.0, -18.0, 1.6, 3.0)
    s.objects += [l_block, tower, ob.bridge("bridge", 36.0, -9.0, 36.0, 9.0, 6.0, 4.0)]
    _scatter_trees(s, rng, 12)
    return s


def school(seed: int = 0) -> SceneSpec:
    rng = np.random.default_rng(seed)
    s = SceneSpec("school", seed, (22.5431, 114.0579, 20.0), (-50.0, -45.0, 50.0, 45.0))
    yard = Polygon([(-42, 0), (-2, 0), (-2, 32), (-42, 32)], [[(-32, 9), (-32, 23), (-12, 23), (-12, 9)]])
    main = ob.flat_building("courtyard", yard, 12.0, "facade_brick", parapet=0.8)
    ob.add_box(main, -37.0, 28.0, 3.0, 3.0, 2.5, "concrete")
    pillars = [(x, y) for x in (9.0, 19.0, 29.0, 39.0) for y in (16.0, 24.0)]
    hall = ob.suspended_building("suspended", box(6, 14, 42, 26), 5.0, 12.0, pillars)
    block = ob.flat_building("classrooms", box(8, -16, 36, -4), 9.0, "facade_plaster", parapet=0.6)
    s.objects += [main, hall, block]
    s.ground_zones = [(box(-45, -40, -5, -10), "court"), (box(-50, -6, 50, -1), "asphalt"),
                      (box(4, 12, 44, 28), "paving")]
    _scatter_trees(s, rng, 8)
    return s


def campus(seed: int = 0, area_m2: float = 40_000.0) -> SceneSpec:
    """A grid of 60 m blocks with random buildings and trees over about `area_m2`."""
    if not 1_000.0 <= area_m2 <= 250_000.0:
        raise InputError(f"campus area must be within 1,000..250,000 m^2, got {area_m2:g}")
    rng = np.random.default_rng(seed)
    half = math.sqrt(area_m2) / 2
    s = SceneSpec("campus", seed, (30.5300, 114.3600, 30.0), (-half, -half, half, half),
                  tile_m=80.0, texture_scale=5.0)
    cell = 60.0
    n = max(1, int(2 * half // cell))
    start = -n * cell / 2
    k = 0
    for i in range(n):
        for j in range(n):
            cx, cy = start + (i + 0.5) * cell, start + (j + 0.5) * cell
            kind = rng.choice(["block", "houses", "tower", "park"], p=[0.4, 0.3, 0.15, 0.15])
            if kind == "block":
                w, d = rng.uniform(20, 40), rng.uniform(10, 25)
                b = ob.flat_building(f"b{k}", box(cx - w / 2, cy - d / 2, cx + w / 2, cy + d / 2),
                                     rng.uniform(8, 20), "facade_concrete", parapet=0.8)
                ob.add_box(b, cx, cy, 3.0, 2.0, 1.5)
                s.objects.append(b)
            elif kind == "houses":
                for dx in (-12.0, 12.0):
                    s.objects.append(ob.pitched_building(f"b{k}_{int(dx)}", cx + dx, cy, 12.0, 8.0,
                                                         float(rng.uniform(-20, 20)), 5.0, 8.5,
                                                         hip=float(rng.choice([0.0, 2.5]))))
            elif kind == "tower":
                t = ob.flat_building(f"b{k}", box(cx - 8, cy - 8, cx + 8, cy + 8), rng.uniform(25, 45),
                                     "facade_plaster", parapet=1.0)
                ob.add_tank(t, cx + 3, cy + 3, 1.5, 3.0)
                s.objects.append(t)
            k += 1
    _scatter_trees(s, rng, int(area_m2 / 800), subdivisions=2)
    s.ground_zones = [(box(-half, start + cell * j - 3, half, start + cell * j + 3), "asphalt") for j in range(n + 1)]
    return s


SCENES: dict[str, Callable[..., SceneSpec]] = {"mini": mini, "zhlp": zhlp, "town": town,
                                               "school": school, "campus": campus}

DESCRIPTIONS = {
    "mini": "two buildings and a tree on 40 x 40 m (CI)",
    "zhlp": "three regular buildings with a dome and tanks, 80 x 70 m (overlap sweeps)",
    "town": "gabled/hipped houses, L-shaped block, tower, bridge over a river, trees, 100 x 100 m",
    "school": "courtyard building, block suspended on pillars, repeated-texture court, 100 x 90 m",
    "campus": "grid of random buildings and trees, size set by --area (planning benchmarks)",
}


def get_spec(name: str, seed: int = 0, **kwargs) -> SceneSpec:
    try:
        fn = SCENES[name]
    except KeyError:
        raise InputError(f"unknown scene {name!r}; built-in scenes: {', '.join(SCENES)}") from None
    return fn(seed, **kwargs) if kwargs else fn(seed)
