"""The replicated regression gate: a baseline made from a replicated sweep (`sgpg sweep --replicates N`, one
configuration) holds each quality metric's value per replicate (scene seed and flight seed k); a new sweep of
the same replicates is judged by the paired differences, replicate by replicate.

A metric fails when the drop is both significant and material: the one-sided paired t-test rejects "no drop"
at `alpha` (the stated false-alarm rate: with no real change, a metric fails at most that often) and the mean
drop exceeds `min_effect` (a drop too small to matter is not worth a red build, however sure). A single run's
gate (eval.experiments.regress) cannot do this: on mini the flight seed alone moves F by 0.5 pt (1 sd) while
its tolerance was 0.5 pt, and it failed the unchanged plan (bench/results/sensitivity_mini.json).
"""

from __future__ import annotations

import math

from eval.experiments.replicates import SUFFIX
from sgpg.contract.status import Outcome
from sgpg.errors import InputError

ALPHA = 0.05
METRICS = {"fscore.0.1": 0.005, "precision.0.1": 0.005, "recall.0.1": 0.005, "without_ground.fscore.0.1": 0.005}


def replicate_values(runs: dict[str, tuple], lookup) -> dict[str, dict[int, float]]:
    """metric -> replicate -> value of a sweep's runs NAME_repK (one configuration)."""
    bases = {SUFFIX.sub("", n) for n in runs if SUFFIX.search(n)}
    if len(bases) != 1:
        raise InputError(f"a replicated gate needs the replicates of one configuration (NAME_repK runs), found "
                         f"{sorted(bases) or 'none'}")
    out: dict[str, dict[int, float]] = {m: {} for m in METRICS}
    for name, (_, m) in runs.items():
        k = SUFFIX.search(name)
        if k is None:
            continue
        if not Outcome.of(m.get("status")).ok:
            raise InputError(f"run {name} did not succeed ({m.get('status')}): a replicate cannot be missing")
        for metric in METRICS:
            v = lookup(m, metric)
            if v is not None:
                out[metric][int(k.group(1))] = float(v)
    return out


def make(runs: dict[str, tuple], lookup, name: str, run_identity: dict | None) -> dict:
    vals = replicate_values(runs, lookup)
    return {"name": name, **({"run": run_identity} if run_identity else {}), "alpha": ALPHA,
            "replicates": {m: {"values": {str(k): v for k, v in sorted(d.items())}, "min_effect": METRICS[m]}
                           for m, d in vals.items() if d}}


def judge(baseline: dict, runs: dict[str, tuple], lookup) -> tuple[bool, str]:
    """(ok, table) of a replicated sweep against a replicated baseline."""
    from scipy.stats import ttest_rel

    alpha = float(baseline.get("alpha", ALPHA))
    vals = replicate_values(runs, lookup)
    lines = [f"paired gate: fail when the drop is significant (one-sided paired t, false-alarm rate {alpha:g}) "
             f"and larger than its minimum effect",
             f"{'metric':28s} {'n':>3s} {'baseline':>9s} {'run':>9s} {'mean change':>12s} {'p (drop)':>9s} "
             f"{'min effect':>10s}  verdict"]
    ok_all = True
    for metric, e in baseline["replicates"].items():
        base = {int(k): float(v) for k, v in e["values"].items()}
        ks = sorted(set(base) & set(vals.get(metric, {})))
        if len(ks) < 2:
            raise InputError(f"{metric}: the run and the baseline share {len(ks)} replicates; the gate needs 2 or "
                             f"more (run the baseline's seeds: sgpg sweep --replicates {len(base)})")
        a, b = [base[k] for k in ks], [vals[metric][k] for k in ks]
        d = [y - x for x, y in zip(a, b)]
        mean = sum(d) / len(d)
        if max(d) - min(d) < 1e-12:
            p = 0.0 if mean < -1e-12 else 1.0
        else:
            p = float(ttest_rel(b, a, alternative="less").pvalue)
        ok = not (p < alpha and -mean > float(e.get("min_effect", 0.0)))
        ok_all &= ok
        lines.append(f"{metric:28s} {len(ks):3d} {sum(a) / len(a):9.4f} {sum(b) / len(b):9.4f} {mean:+12.4f} "
                     f"{p if math.isfinite(p) else 1.0:9.3f} {float(e.get('min_effect', 0.0)):10.4f}  "
                     f"{'ok' if ok else 'WORSE'}")
    return ok_all, "\n".join(lines)
