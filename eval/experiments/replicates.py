"""Replicated comparisons: every configuration of a sweep run over N scene seeds and flight seeds, the same
N for every configuration (replicate k: scene seed k, flight seed k), so that configurations are compared
pair by pair on the same scenes and the same winds.

For each configuration: n, mean, standard deviation and the 95% confidence interval (Student's t) of F,
precision and recall at 0.1 m and of the buildings-only F. For each pair of configurations: the paired
difference (the second less the first, replicate by replicate), its 95% interval, the two-sided paired
t-test's p-value and whether the interval excludes zero. A difference whose interval holds zero is inside
the noise: the docs and the default-planner rule decide on nothing else.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import re
from pathlib import Path

import numpy as np

from eval.config import RunConfig
from sgpg.errors import InputError
from sgpg.options import set_path

METRICS = ("fscore_0.1", "precision_0.1", "recall_0.1", "fscore_buildings_0.1", "n_images", "energy_j")
SUFFIX = re.compile(r"_rep(\d+)$")
CONFIDENCE = 0.95


def replicate(runs: list[tuple[str, RunConfig]], n: int, first_seed: int = 0) -> list[tuple[str, RunConfig]]:
    """Each run n times: replicate k with scene seed and flight seed first_seed + k, named NAME_repK; seed by
    seed, so that a sweep cut short has whole pairs."""
    if n < 2:
        raise InputError(f"--replicates needs at least 2 (an interval needs two values), got {n}")
    out = []
    for k in range(n):
        seed = first_seed + k
        out += [(f"{name}_rep{k}", set_path(set_path(cfg, "scene.seed", seed), "flight.seed", seed)) for name, cfg in runs]
    return out


def _t(df: int) -> float:
    from scipy.stats import t

    return float(t.ppf(0.5 + CONFIDENCE / 2, df))


def interval(values) -> dict:
    """n, mean, sd and the 95% t interval of the finite values."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], float)
    if len(v) == 0:
        return {"n": 0, "mean": None, "sd": None, "ci": [None, None]}
    if len(v) == 1:
        return {"n": 1, "mean": float(v[0]), "sd": None, "ci": [None, None]}
    sd = float(v.std(ddof=1))
    h = _t(len(v) - 1) * sd / math.sqrt(len(v))
    return {"n": int(len(v)), "mean": float(v.mean()), "sd": sd, "ci": [float(v.mean() - h), float(v.mean() + h)]}


def paired(a: dict, b: dict) -> dict:
    """The paired difference b - a over the replicates both have (dicts replicate -> value)."""
    from scipy.stats import ttest_rel

    ks = sorted(k for k in set(a) & set(b) if a[k] is not None and b[k] is not None)
    out = interval([b[k] - a[k] for k in ks])
    lo, hi = out["ci"]
    out["excludes_zero"] = bool(lo is not None and (lo > 0 or hi < 0))
    if len(ks) < 2:
        out["p"] = None
    elif out["sd"] < 1e-12:              # the same difference every time: certain, or none at all
        out["p"] = 0.0 if abs(out["mean"]) > 1e-12 else 1.0
    else:
        out["p"] = float(ttest_rel([b[k] for k in ks], [a[k] for k in ks]).pvalue)
    return out


def groups(rows: list[dict]) -> dict[str, dict[int, dict]]:
    """configuration -> replicate -> row."""
    out: dict[str, dict[int, dict]] = {}
    for r in rows:
        m = SUFFIX.search(r["name"])
        if m:
            out.setdefault(r["name"][:m.start()], {})[int(m.group(1))] = r
    return out


def _ok(r: dict) -> bool:
    from sgpg.contract.status import Outcome

    return bool(r.get("status")) and Outcome.of(r["status"]).ok


def summarise(rows: list[dict]) -> dict:
    """Per configuration and per pair (see the module text). A failed replicate counts as missing."""
    g = groups(rows)
    vals = {c: {m: {k: (r.get(m) if _ok(r) else None) for k, r in reps.items()} for m in METRICS} for c, reps in g.items()}
    configs = {c: {"replicates": len(g[c]), "failed": sum(not _ok(r) for r in g[c].values())}
               | {m: interval(vals[c][m].values()) for m in METRICS} for c in g}
    pairs = [{"a": a, "b": b} | {m: paired(vals[a][m], vals[b][m]) for m in METRICS}
             for a, b in itertools.combinations(g, 2)]
    return {"confidence": CONFIDENCE, "configs": configs, "pairs": pairs}


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.2f}"


def markdown(s: dict) -> str:
    lines = [f"# Replicates: mean and {round(100 * s['confidence'])}% interval over scene and flight seeds\n",
             "| configuration | n | F % | precision % | recall % | F buildings % | images |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for c, v in s["configs"].items():
        cells = [f"{_pct(v[m]['mean'])} [{_pct(v[m]['ci'][0])}, {_pct(v[m]['ci'][1])}]" for m in METRICS[:4]]
        im = v["n_images"]
        cells.append("-" if im["mean"] is None else f"{im['mean']:.1f} [" + ", ".join(
            "-" if x is None else f"{x:.1f}" for x in im["ci"]) + "]")
        lines.append(f"| {c} | {v['fscore_0.1']['n']} of {v['replicates']} | " + " | ".join(cells) + " |")
    failed = [f"{c}: {v['failed']} of {v['replicates']}" for c, v in s["configs"].items() if v.get("failed")]
    if failed:
        lines += ["", "Failed replicates (a run whose status is not ok, such as a failed aerial triangulation) are "
                  "missing from n and from every pair they belong to: " + "; ".join(failed) + "."]
    if s["pairs"]:
        lines += ["", "Paired differences (second less first, replicate by replicate; points of %):", "",
                  "| first | second | n | F | interval | p | excludes 0 | F buildings | interval | excludes 0 |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for p in s["pairs"]:
            f, fb = p["fscore_0.1"], p["fscore_buildings_0.1"]
            pv = "-" if f["p"] is None else f"{f['p']:.3f}"
            lines.append(f"| {p['a']} | {p['b']} | {f['n']} | {_pct(f['mean'])} | [{_pct(f['ci'][0])}, {_pct(f['ci'][1])}] | "
                         f"{pv} | {'yes' if f['excludes_zero'] else 'no'} | "
                         f"{_pct(fb['mean'])} | [{_pct(fb['ci'][0])}, {_pct(fb['ci'][1])}] | "
                         f"{'yes' if fb['excludes_zero'] else 'no'} |")
    return "\n".join(lines) + "\n"


def write(out: Path, rows: list[dict]) -> dict | None:
    """SWEEP/replicates.json, .md and .csv when the sweep has replicates; the summary (None without)."""
    if not groups(rows):
        return None
    s = summarise(rows)
    (out / "replicates.json").write_text(json.dumps(s, indent=1))
    (out / "replicates.md").write_text(markdown(s))
    with open(out / "replicates.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["configuration", "metric", "n", "mean", "sd", "ci_low", "ci_high"])
        for c, v in s["configs"].items():
            for m in METRICS:
                w.writerow([c, m, v[m]["n"], v[m]["mean"], v[m]["sd"], *v[m]["ci"]])
    return s
