"""RUN/stages.json: what each finished stage ran with and produced, so that a run can resume.

For every finished stage the ledger holds the hash of its config section, of its input files and of
each of its outputs (files, or every file of a folder). A stage counts as up to date only when all
three still match; an output that is missing or whose bytes changed (a killed process, a hand edit)
makes it stale, so it is re-run, never trusted. plan.json holds no wall-clock time (those are in
planning/timings.json), so planning again with the same result leaves the flight up to date. The ledger is
written atomically, and a stage's entry is dropped before its outputs are replaced and written back
only after they all are. Each entry also records the code version it was made with (eval.pipeline.provenance),
which does not decide whether it is up to date.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from dataclasses import asdict
from pathlib import Path

from sgpg.contract.records import write_text_atomic

log = logging.getLogger(__name__)

LEDGER_FORMAT = 1
_CACHE: dict[tuple, str] = {}


def file_hash(path: Path) -> str:
    """sha256 of a file's bytes, memoised on (path, size, mtime) within the process."""
    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    if key not in _CACHE:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        _CACHE[key] = h.hexdigest()
    return _CACHE[key]


def path_hash(path: Path) -> str | None:
    """Hash of a file, or of a folder (names and bytes of every file under it, links followed); None
    when it does not exist."""
    path = Path(path)
    if path.is_file():
        return file_hash(path)
    if not path.is_dir():
        return None
    h = hashlib.sha256()
    for root, dirs, files in os.walk(path, followlinks=True):
        dirs.sort()
        for name in sorted(files):
            p = Path(root) / name
            h.update(os.path.relpath(p, path).encode() + b"\0" + file_hash(p).encode())
    return h.hexdigest()


def inputs_hash(paths: list[Path]) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).name.encode() + b"\0" + (path_hash(p) or "<missing>").encode())
    return h.hexdigest()


def config_hash(section) -> str:
    data = asdict(section) if hasattr(section, "__dataclass_fields__") else section
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def settings(section) -> dict:
    """A config section as JSON-able data (what the ledger records a stage ran with)."""
    return json.loads(json.dumps(asdict(section), default=str))


class Ledger:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.entries: dict[str, dict] = {}
        if self.path.is_file():
            try:
                doc = json.loads(self.path.read_text())
            except (json.JSONDecodeError, OSError):
                log.warning("%s is unreadable: every stage will be redone", self.path)
                doc = {}
            if isinstance(doc, dict) and doc.get("format") == LEDGER_FORMAT and isinstance(doc.get("stages"), dict):
                self.entries = doc["stages"]
            elif doc:
                log.info("%s is from an older sgpg: every stage will be redone", self.path)

    def _save(self) -> None:
        write_text_atomic(self.path, json.dumps({"format": LEDGER_FORMAT, "stages": self.entries}, indent=1) + "\n")

    def up_to_date(self, stage: str, cfg_hash: str, in_hash: str, outputs: dict[str, Path],
                   settings_now: dict | None = None) -> bool:
        e = self.entries.get(stage)
        if not e or not self.same_settings(stage, cfg_hash, settings_now) or e.get("inputs") != in_hash:
            return False
        recorded = e.get("outputs", {})
        return set(recorded) == set(outputs) and all(path_hash(p) == recorded[k] for k, p in outputs.items())

    def same_settings(self, stage: str, cfg_hash: str, settings_now: dict | None = None) -> bool:
        """Whether the stage was recorded with these settings: the same hash, or (given settings_now) no setting
        that differs, a setting added to the code since the record counting as the same when it is None (the
        neutral default of an option added later), so that a folder made before it is not redone."""
        e = self.entries.get(stage) or {}
        if e.get("config") == cfg_hash:
            return True
        return settings_now is not None and e.get("settings") is not None and not differences(e["settings"], settings_now)

    def code(self, stage: str) -> str | None:
        """The code version the stage was recorded with (eval.pipeline.provenance), None when not recorded."""
        return (self.entries.get(stage) or {}).get("code")

    def drop(self, stage: str) -> None:
        if self.entries.pop(stage, None) is not None:
            self._save()

    def complete(self, stage: str, cfg_hash: str, in_hash: str, outputs: dict[str, Path], seconds: float,
                 settings: dict | None = None, inputs: list[Path] = (), code: str | None = None) -> None:
        self.entries[stage] = {"config": cfg_hash, "inputs": in_hash, "code": code,
                               "input_files": {str(p): path_hash(p) for p in inputs},
                               "outputs": {k: path_hash(p) for k, p in outputs.items()},
                               "seconds": seconds, "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
                               "settings": settings}
        self._save()

    def why_stale(self, stage: str, cfg_hash: str, settings_now: dict, inputs: list[Path],
                  outputs: dict[str, Path], root: Path) -> list[str]:
        """What differs between the stage's record and now, each in words: a setting (old -> new), an input
        file (old and new hash) or an output; empty when the stage is up to date."""
        e = self.entries.get(stage)
        if not e:
            return ["it has not finished in this folder"]
        out = []
        if not self.same_settings(stage, cfg_hash, settings_now):
            diff = differences(e.get("settings") or {}, settings_now)
            out += [f"setting {d}" for d in diff] or ["its settings changed"]
        rel = lambda p: os.path.relpath(p, root)  # noqa: E731
        recorded = e.get("input_files") or {}
        for p in inputs:
            old, new = recorded.get(str(p)), path_hash(p)
            if str(p) in recorded and old != new:
                out.append(f"input {rel(p)} changed ({_short(old)} -> {_short(new)})")
        if not recorded and e.get("inputs") != inputs_hash(inputs):
            out.append("its inputs changed")
        for name, p in outputs.items():
            if (e.get("outputs") or {}).get(name) != path_hash(p):
                out.append(f"output {rel(p)} " + ("is missing" if not (p.exists() or p.is_symlink()) else
                                                  "changed since it was made"))
        return out


def _short(h: str | None) -> str:
    return "missing" if h is None else h[:10]


def differences(old, new, prefix: str = "") -> list[str]:
    """The leaves that differ between two settings documents, as 'path old -> new'."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            out += differences(old.get(k), new.get(k), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix.rstrip('.')} {old!r} -> {new!r}"]
