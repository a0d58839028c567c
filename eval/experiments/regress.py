"""`sgpg regress`: compare a run's (or a sweep's) metrics with a committed baseline.

The baseline JSON holds, per metric, the value and a tolerance (absolute `abs` and relative `rel`;
the allowance is the larger of the two) and its direction: quality metrics (precision, recall,
F-score, reconstructable fraction, registered images) fail when they drop by more than the
allowance; cost metrics (images, path length, planned flight time, energy) fail when they rise by more.
The gate judges deterministic quantities only: a baseline that lists a wall-clock time is refused
(times are measured by the benchmarks). A run whose status is not "ok" fails. `--update` rewrites the baseline's values from the run
(an existing baseline keeps its name, note, metrics and tolerances). A baseline made from a replicated sweep
is judged by paired tests instead (eval.experiments.paired_gate).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from eval.experiments.replicates import SUFFIX
from eval.experiments.verify import identity, identity_problems, ledger_problems, score_problems
from sgpg.contract.paths import RunPaths
from sgpg.contract.records import MetricsRecord, read_json_file, write_text_atomic
from sgpg.contract.status import Outcome
from sgpg.contract.validate import Doc
from sgpg.errors import InputError

# metric: (direction, default absolute tolerance, default relative tolerance)
DEFAULTS = {
    "fscore.0.1": ("quality", 0.03, 0.0),
    "precision.0.1": ("quality", 0.03, 0.0),
    "recall.0.1": ("quality", 0.03, 0.0),
    "plan.reconstructable_fraction": ("quality", 0.01, 0.0),
    "n_registered": ("quality", 2, 0.0),
    "n_images": ("cost", 0, 0.05),
    "plan.path_length_m": ("cost", 0, 0.05),
    "plan.flight_time_s": ("cost", 0, 0.05),
    "plan.energy_j": ("cost", 0, 0.05),
}



@dataclass
class Change:
    metric: str
    direction: str
    baseline: float | None
    value: float | None
    allowance: float
    ok: bool

    @property
    def delta(self):
        return None if self.baseline is None or self.value is None else self.value - self.baseline


def lookup(m: dict, path: str):
    """metrics value at a dotted path; threshold keys such as '0.1' stay whole ('fscore.0.1')."""
    head, _, rest = path.partition(".")
    if head in ("precision", "recall", "fscore"):
        return (m.get(head) or {}).get(rest)
    if not rest:
        return m.get(head)
    return lookup(m.get(head) or {}, rest) if isinstance(m.get(head), dict) else None


def make_baseline(metrics: dict, name: str, run: dict | None = None) -> dict:
    """A baseline of these metrics with the default tolerances, and the run's identity (scene, planner, ...)."""
    entries = {}
    for k, (direction, a, r) in DEFAULTS.items():
        v = lookup(metrics, k)
        if v is not None:
            entries[k] = {"value": v, "direction": direction, "abs": a, "rel": r}
    return {"name": name, **({"run": run} if run is not None else {}), "metrics": entries}


def compare(metrics: dict, baseline: dict) -> tuple[bool, list[Change]]:
    changes, ok_all = [], Outcome.of(metrics.get("status")).ok
    for k, e in baseline["metrics"].items():
        v, b = lookup(metrics, k), e["value"]
        allow = max(float(e.get("abs", 0.0)), float(e.get("rel", 0.0)) * abs(b))
        if v is None:
            ok = False
        elif e["direction"] == "quality":
            ok = v >= b - allow - 1e-12
        else:
            ok = v <= b + allow + 1e-12
        ok_all &= ok
        changes.append(Change(k, e["direction"], b, v, allow, ok))
    return ok_all, changes


def table(changes: list[Change], status: str) -> str:
    lines = [f"status: {status}", f"{'metric':32s} {'baseline':>12s} {'run':>12s} {'change':>10s} {'allowed':>10s}  verdict"]
    for c in changes:
        d = "-" if c.delta is None else f"{c.delta:+.4g}"
        v = "-" if c.value is None else f"{c.value:.4g}"
        sign = "-" if c.direction == "quality" else "+"
        lines.append(f"{c.metric:32s} {c.baseline:12.4g} {v:>12s} {d:>10s} {sign}{c.allowance:9.4g}  {'ok' if c.ok else 'WORSE'}")
    return "\n".join(lines)


def _metrics(path: Path) -> dict:
    return MetricsRecord.from_json(path).to_dict()


def load_run_metrics(path: Path) -> dict[str, tuple[Path, dict]]:
    """{name: (run folder, metrics)} of a run folder, its metrics.json, or every run of a sweep folder."""
    path = Path(path)
    if path.is_file():
        return {path.parent.name: (path.parent, _metrics(path))}
    if not path.exists():
        raise InputError(f"{path} does not exist")
    if RunPaths(path).metrics_json.is_file():
        return {path.name: (path, _metrics(RunPaths(path).metrics_json))}
    found = [RunPaths(p) for p in sorted(path.iterdir()) if p.is_dir()]
    runs = {r.root.name: (r.root, _metrics(r.metrics_json)) for r in found if r.metrics_json.is_file()}
    if not runs:
        raise InputError(f"{path} holds no metrics.json (run `sgpg run` or `sgpg evaluate` first)")
    return runs


def problems(folder: Path, metrics: dict) -> list[str]:
    """Why the run's metrics cannot be trusted as they stand (eval.experiments.verify); empty when they can."""
    return ledger_problems(folder) + score_problems(metrics, folder)


def _wall_clock(metric: str) -> bool:
    return metric == "plan.planning_time_s" or metric.startswith("timings.") or "seconds" in metric


def _check_baseline(doc, where: str) -> dict[str, dict]:
    """{name: baseline} of a baseline file (one baseline, or a map of names to baselines), validated."""
    if not isinstance(doc, dict):
        raise InputError(f"{where}: expected a JSON object, got {type(doc).__name__}")
    docs = {doc.get("name", "baseline"): doc} if "metrics" in doc else doc
    for name, b in docs.items():
        d = Doc(b, f"{where}[{name}]")
        for k, e in d.dict("metrics").items():
            if _wall_clock(k):
                raise InputError(f"{where}[{name}].metrics.{k} is a wall-clock time: times vary with the machine's "
                                 "load and belong to a benchmark (bench/), not to the regression gate")
            ed = Doc(e, f"{where}[{name}].metrics.{k}")
            ed.num("value"), ed.num("abs", 0.0, optional=True), ed.num("rel", 0.0, optional=True)
            ed.str("direction", ("quality", "cost"))
    return docs


def _refreshed(old: dict[str, dict], new: dict, single: bool) -> dict:
    """An existing baseline with the new run's values: its names, notes, metrics and tolerances kept
    (a quality-only baseline stays quality-only)."""
    fresh = {new.get("name", "baseline"): new} if "metrics" in new else new
    only = next(iter(fresh.values())) if len(fresh) == 1 else None
    out = {}
    for name, b in old.items():
        src = fresh.get(name) or only
        if src is None:
            out[name] = b
            continue
        metrics = {k: {**e, "value": src["metrics"][k]["value"]} if k in src["metrics"] else e
                   for k, e in b["metrics"].items()}
        out[name] = {**b, **({"run": src["run"]} if "run" in src else {}), "metrics": metrics}
    return next(iter(out.values())) if single else out


def _update(baseline_path: Path, runs: dict[str, tuple[Path, dict]]) -> tuple[bool, str]:
    """Rewrite the baseline from runs that are ok and verified; a failed or inconsistent run is refused."""
    for name, (folder, m) in runs.items():
        if not Outcome.of(m.get("status")).ok:
            raise InputError(f"--update refused: run {name} did not succeed ({m.get('status')})")
        found = problems(folder, m)
        if found:
            raise InputError(f"--update refused: run {name} cannot be verified: {found[0]}")
    made = {n: make_baseline(m, n, identity(f)) for n, (f, m) in runs.items()}
    doc = next(iter(made.values())) if len(made) == 1 else made
    if baseline_path.is_file():
        raw = read_json_file(baseline_path)
        doc = _refreshed(_check_baseline(raw, str(baseline_path)), doc, single="metrics" in raw)
    baseline_path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(baseline_path, json.dumps(doc, indent=1) + "\n")
    return True, f"baseline {baseline_path} updated from {len(runs)} run(s)"


def _paired(baseline_path: Path, runs: dict[str, tuple[Path, dict]], update: bool) -> tuple[bool, str]:
    """The replicated gate (eval.experiments.paired_gate), every replicate verified first."""
    from eval.experiments import paired_gate

    for name, (folder, m) in runs.items():
        found = problems(folder, m)
        if found:
            return False, f"{name}: NOT VERIFIED: {found[0]}"
    if update:
        old = read_json_file(baseline_path) if baseline_path.is_file() else {}
        first = next(iter(runs.values()))[0]
        doc = paired_gate.make(runs, lookup, old.get("name", baseline_path.stem), identity(first))
        doc = {**{k: v for k, v in old.items() if k in ("note", "alpha")}, **doc}
        write_text_atomic(baseline_path, json.dumps(doc, indent=1) + "\n")
        return True, f"replicated baseline {baseline_path} updated from {len(runs)} replicates"
    b = read_json_file(baseline_path)
    identity_problems(b, identity(next(iter(runs.values()))[0]), str(baseline_path))
    return paired_gate.judge(b, runs, lookup)


def regress(baseline_path: Path, run: Path, update: bool = False) -> tuple[bool, str]:
    """Judge every run against its baseline entry, each run verified first (a run whose files or scores do
    not hold together fails, with the reason); a baseline of another run is refused in one line. A baseline
    with `replicates` (or --update from a replicated sweep into a new file) is the paired gate."""
    runs = load_run_metrics(run)
    baseline_path = Path(baseline_path)
    replicated = all(SUFFIX.search(n) for n in runs) and len(runs) >= 2
    if baseline_path.is_file() and "replicates" in (read_json_file(baseline_path) or {}):
        return _paired(baseline_path, runs, update)
    if update and replicated and not baseline_path.is_file():
        return _paired(baseline_path, runs, update)
    if update:
        return _update(baseline_path, runs)
    if not baseline_path.exists():
        raise InputError(f"baseline {baseline_path} does not exist (create it with --update)")
    baselines = _check_baseline(read_json_file(baseline_path), str(baseline_path))
    ok_all, parts = True, []
    for name, (folder, m) in runs.items():
        b = baselines.get(name) or (next(iter(baselines.values())) if len(baselines) == 1 else None)
        if b is None:
            parts.append(f"{name}: no baseline entry")
            ok_all = False
            continue
        identity_problems(b, identity(folder), f"{baseline_path} ({b.get('name', name)})")
        found = problems(folder, m)
        ok, changes = compare(m, b)
        ok_all &= ok and not found
        parts.append(f"== {name}\n" + table(changes, str(m.get("status")))
                     + "".join(f"\nNOT VERIFIED: {p}" for p in found))
    return ok_all, "\n".join(parts)
