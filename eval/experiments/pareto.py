"""Pareto fronts of a sweep: how much model each planner buys for what it costs.

Cost is the image count, the energy of Eq. 6 (planned) or the energy the simulator drew (flown); quality
is the F-score at 0.1 m, or the planner's own reconstructable fraction for a planning-only sweep. A run is
on its planner's front when no other run of that planner costs less (or the same) and scores higher.
Between two front runs the front is interpolated linearly in cost, so that planners compare at equal cost;
outside a front's cheapest and dearest run it has no value (no extrapolation). Writes SWEEP/pareto.csv,
pareto.md and sweep_pareto.png; `sgpg pareto --sweep A --sweep B --out DIR` draws the fronts of several
sweeps' runs together (read_sweeps).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

COSTS = {"n_images": ("images", 1.0), "energy_j": ("energy, Eq. 6 (kJ)", 1e-3),
         "energy_flown_j": ("energy as flown (kJ)", 1e-3)}
QUALITIES = {"fscore_0.1": "F-score at 0.1 m", "fscore_buildings_0.1": "F-score at 0.1 m without the ground",
             "reconstructable": "reconstructable fraction (planner)"}
GROUP = ("scene", "proxy", "planner")


def _number(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def front(points) -> list[tuple[float, float]]:
    """The non-dominated (cost, quality) points, cheapest first: each scores higher than every cheaper one."""
    pts = [(c, q) for c, q in ((_number(c), _number(q)) for c, q in points) if c is not None and q is not None]
    out, best = [], -math.inf
    for c, q in sorted(pts, key=lambda p: (p[0], -p[1])):
        if q > best:
            out.append((c, q))
            best = q
    return out


def quality_at(fr: list[tuple[float, float]], cost: float) -> float | None:
    """The front's quality at `cost`, linear between its points; None outside them."""
    if not fr or cost < fr[0][0] or cost > fr[-1][0]:
        return None
    for (c0, q0), (c1, q1) in zip(fr, fr[1:]):
        if c0 <= cost <= c1:
            return q0 + (q1 - q0) * (cost - c0) / (c1 - c0)
    return fr[-1][1]            # a front of one point, at exactly its cost


def cost_to_reach(fr: list[tuple[float, float]], quality: float) -> float | None:
    """The least cost at which the front reaches `quality` (linear between its points); None if it never does."""
    if not fr:
        return None
    if fr[0][1] >= quality:
        return fr[0][0]
    for (c0, q0), (c1, q1) in zip(fr, fr[1:]):
        if q0 < quality <= q1:
            return c0 + (c1 - c0) * (quality - q0) / (q1 - q0)
    return None


def quality_key(rows: list[dict]) -> str:
    return "fscore_0.1" if any(_number(r.get("fscore_0.1")) is not None for r in rows) else "reconstructable"


def quality_keys(rows: list[dict]) -> list[str]:
    """The headline quality, then the buildings-only F beside it when the runs have one."""
    qk = quality_key(rows)
    more = ["fscore_buildings_0.1"] if qk == "fscore_0.1" and any(
        _number(r.get("fscore_buildings_0.1")) is not None for r in rows) else []
    return [qk] + more


def groups(rows: list[dict]) -> dict[str, list[dict]]:
    """Rows by planner (with the scene and proxy in the label when the sweep varies them)."""
    varied = [k for k in GROUP if k == "planner" or len({str(r.get(k)) for r in rows}) > 1]
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(" ".join(str(r.get(k)) for k in varied), []).append(r)
    return out


def fronts(rows: list[dict], cost: str, quality: str) -> dict[str, list[tuple[float, float]]]:
    return {g: front((r.get(cost), r.get(quality)) for r in rs) for g, rs in groups(rows).items()}


def used_costs(rows: list[dict]) -> list[str]:
    return [c for c in COSTS if any(_number(r.get(c)) is not None for r in rows)]


def _fmt(v, scale=1.0, pct=False) -> str:
    if v is None:
        return "-"
    return f"{100 * v:.2f}" if pct else f"{v * scale:,.0f}" if scale == 1.0 else f"{v * scale:,.1f}"


def markdown(rows: list[dict]) -> str:
    """Per cost: every planner's quality at the costs of all front points, and the cost each needs to reach
    the best score of every planner."""
    keys = quality_keys(rows)
    parts = [f"# Pareto fronts: {' and '.join(QUALITIES[k] for k in keys)} against cost\n"]
    for qk, ck in ((q, c) for q in keys for c in used_costs(rows)):
        label, scale = COSTS[ck]
        frs = fronts(rows, ck, qk)
        names = list(frs)
        head = f"| {label} | " + " | ".join(f"{n} %" for n in names) + " |"
        lines = [f"## {QUALITIES[qk]} against {label}\n", head, "|" + " --- |" * (len(names) + 1)]
        for x in sorted({c for fr in frs.values() for c, _ in fr}):
            lines.append(f"| {_fmt(x, scale)} | " + " | ".join(_fmt(quality_at(frs[n], x), pct=True) for n in names) + " |")
        lines += ["", f"| {label} needed to reach | " + " | ".join(names) + " |", "|" + " --- |" * (len(names) + 1)]
        for goal in names:
            if frs[goal]:
                q = frs[goal][-1][1]
                lines.append(f"| {goal}'s best, {100 * q:.2f}% | "
                             + " | ".join(_fmt(cost_to_reach(frs[n], q), scale) for n in names) + " |")
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


def write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["group", "cost", "cost_value", "quality", "quality_value", "run", "on_front"])
        for qk, ck in ((q, c) for q in quality_keys(rows) for c in used_costs(rows)):
            for g, rs in groups(rows).items():
                fr = set(front((r.get(ck), r.get(qk)) for r in rs))
                for r in rs:
                    c, q = _number(r.get(ck)), _number(r.get(qk))
                    if c is not None and q is not None:
                        w.writerow([g, ck, c, qk, q, r["name"], (c, q) in fr])


def plot(path: Path, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    qk, costs = quality_key(rows), used_costs(rows)
    fig, axes = plt.subplots(1, len(costs), figsize=(4.6 * len(costs), 4.0), dpi=100, squeeze=False)
    for ax, ck in zip(axes[0], costs):
        label, scale = COSTS[ck]
        for k, (g, rs) in enumerate(groups(rows).items()):
            colour = f"C{k % 10}"
            pts = [(_number(r.get(ck)), _number(r.get(qk))) for r in rs]
            pts = [(c * scale, 100 * q) for c, q in pts if c is not None and q is not None]
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], color=colour, alpha=0.35, s=18)
            fr = front((r.get(ck), r.get(qk)) for r in rs)
            ax.plot([c * scale for c, _ in fr], [100 * q for _, q in fr], "o-", color=colour, label=g)
        ax.set_xlabel(label)
        ax.set_ylabel(f"{QUALITIES[qk]} %")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("each planner's front (lines); faded: runs off the front")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def read_sweeps(folders: list[Path]) -> list[dict]:
    """The rows of the sweep.csv of each sweep folder, in order (values as the file has them)."""
    from sgpg.errors import InputError

    rows = []
    for folder in folders:
        path = Path(folder) / "sweep.csv"
        if not path.is_file():
            raise InputError(f"{folder} holds no sweep.csv (run `sgpg sweep --out {folder}` first)")
        with open(path, newline="") as f:
            got = list(csv.DictReader(f))
        if got and not {"name", "planner", "n_images"} <= set(got[0]):
            raise InputError(f"{path} is not a sweep table (no name/planner/n_images columns)")
        rows += [{k: (None if v == "" else v) for k, v in r.items()} for r in got]
    if not rows:
        raise InputError("the sweeps have no runs")
    return rows


def write(out: Path, rows: list[dict]) -> bool:
    """The Pareto outputs of a sweep; False (nothing written) when no run has both a cost and a quality."""
    qk = quality_key(rows)
    if not any(_number(r.get(qk)) is not None and any(_number(r.get(c)) is not None for c in COSTS) for r in rows):
        return False
    write_csv(out / "pareto.csv", rows)
    (out / "pareto.md").write_text(markdown(rows))
    plot(out / "sweep_pareto.png", rows)
    return True
