"""The code a stage ran with, recorded beside its settings in RUN/stages.json.

The ledger decides whether a stage is up to date from its settings, inputs and outputs, not from the code: a run
resumed after an upgrade keeps what it has. The code version is recorded so that it can be seen (and is warned
about on resume) when a run folder mixes stages of different code: the package version, and in a git checkout the
commit, with "+dirty" when the checkout had uncommitted changes.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

import sgpg

ROOT = Path(sgpg.__file__).resolve().parents[1]


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """'0.1.0', or '0.1.0+g<commit>' ('+dirty' after it) when the package runs from a git checkout."""
    version = sgpg.__version__
    if not (ROOT / ".git").exists():
        return version
    commit = _git("rev-parse", "--short=12", "HEAD")
    if not commit:
        return version
    dirty = _git("status", "--porcelain", "--untracked-files=no", "--", "sgpg", "sim", "eval", "scenes")
    return f"{version}+g{commit}" + ("+dirty" if dirty else "")
