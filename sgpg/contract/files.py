"""Run-directory file helpers: atomic output folders and deterministic JSON."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from sgpg.errors import InputError


@contextlib.contextmanager
def atomic_dir(target: Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside `target`; it becomes `target` only if the block succeeds.

    On any exception the temporary folder is removed, so no partial output is ever left behind.
    """
    target = Path(target)
    if target.exists() and any(target.iterdir()) and not overwrite:
        raise InputError(f"output folder {target} exists and is not empty (pass --overwrite to replace it)")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if target.exists():
        shutil.rmtree(target)
    os.chmod(tmp, 0o755)
    os.replace(tmp, target)


def _clean_floats(obj, ndigits: int):
    if isinstance(obj, float):
        if not math.isfinite(obj):
            return None
        return round(obj, ndigits)
    if isinstance(obj, dict):
        return {str(k): _clean_floats(v, ndigits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_floats(v, ndigits) for v in obj]
    if hasattr(obj, "tolist"):
        return _clean_floats(obj.tolist(), ndigits)
    if hasattr(obj, "item"):
        return _clean_floats(obj.item(), ndigits)
    return obj


def dumps(obj, ndigits: int = 6) -> str:
    """Deterministic JSON text: floats rounded to `ndigits`, non-finite floats as null, stable order."""
    return json.dumps(_clean_floats(obj, ndigits), indent=1, sort_keys=False) + "\n"


@contextlib.contextmanager
def redirect_fd(fd: int, path: str | Path = os.devnull) -> Iterator[None]:
    """Send a file descriptor (1 stdout, 2 stderr) to `path` for the block, for C libraries that print
    (COLMAP's glog, pybullet's EGL banner) where Python's own streams cannot catch them."""
    import sys

    (sys.stdout if fd == 1 else sys.stderr).flush()
    with open(path, "a") as f:
        saved = os.dup(fd)
        try:
            os.dup2(f.fileno(), fd)
            yield
        finally:
            _flush_c_streams()           # what C buffered while redirected goes to `path`, not out later
            os.dup2(saved, fd)
            os.close(saved)


def _flush_c_streams() -> None:
    import ctypes

    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):       # no C library handle on this platform: nothing to flush
        pass
