"""One writer per run folder: RUN/.sgpg.lock, held with flock(2) for as long as a command writes there.

The kernel releases the lock when its holder exits, however it exits (SIGKILL, a crash), so a lock of a
dead process is simply taken over; the file's text only says who holds it (PID, command, host, since),
for the one-line refusal a second writer gets. Locks are re-entrant within one process (a command that
runs several stages on one folder takes it once); a process never waits for a lock.
"""

from __future__ import annotations

import fcntl
import json
import logging
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from sgpg.errors import InputError

log = logging.getLogger(__name__)


class FolderBusy(InputError):
    """Another process is writing into the folder (exit 2: the user's request cannot run now)."""


@dataclass
class _Held:
    fd: int
    count: int = 1
    info: dict = field(default_factory=dict)


_HELD: dict[str, _Held] = {}      # the locks this process holds, by resolved path (mirrors the kernel's table)


def _holder_text(fd: int) -> dict:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        doc = json.loads(os.read(fd, 65536).decode() or "{}")
        return doc if isinstance(doc, dict) else {}
    except (OSError, ValueError, UnicodeDecodeError):
        return {}


def describe(info: dict) -> str:
    since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(info["since"])) if "since" in info else "?"
    return f"PID {info.get('pid', '?')} on {info.get('host', '?')} (`{info.get('command', '?')}`, since {since})"


def acquire(path: Path, command: str | None = None) -> None:
    """Take the lock at `path` (its folder must exist), or raise FolderBusy naming the holder."""
    key = str(Path(path).resolve())
    if key in _HELD:
        _HELD[key].count += 1
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _holder_text(fd)
        os.close(fd)
        raise FolderBusy(f"{Path(path).parent} is in use by another sgpg: {describe(holder)}; wait for it to end "
                         f"(a lock of a process that has ended is taken over by itself)") from None
    except OSError:
        os.close(fd)
        raise
    before = _holder_text(fd)
    if before.get("pid") and before.get("pid") != os.getpid():
        log.info("took over the lock of %s, which has ended", describe(before))
    info = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.time(),
            "command": command or "sgpg " + " ".join(sys.argv[1:])}
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, (json.dumps(info) + "\n").encode())
    _HELD[key] = _Held(fd, 1, info)


def release(path: Path) -> None:
    """Give the lock back (the last release of this process frees it)."""
    key = str(Path(path).resolve())
    held = _HELD.get(key)
    if held is None:
        return
    held.count -= 1
    if held.count == 0:
        del _HELD[key]
        try:
            os.ftruncate(held.fd, 0)
        except OSError:             # a read-only or full disk: the kernel's lock is what counts
            pass
        fcntl.flock(held.fd, fcntl.LOCK_UN)
        os.close(held.fd)


def holds(path: Path) -> bool:
    return str(Path(path).resolve()) in _HELD
