"""Checks for documents read from files: keys, types, finiteness, ranges. Each raises `InputError`
with the file and the key at fault, so that a damaged file is one readable line, never a traceback
deep in a later stage."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sgpg.errors import InputError


class Doc:
    """A JSON object being read, with the place it came from for error messages."""

    def __init__(self, obj: Any, where: str):
        if not isinstance(obj, dict):
            raise InputError(f"{where}: expected a JSON object, got {type(obj).__name__}")
        self.obj, self.where = obj, where

    def _get(self, key: str, optional: bool = False):
        if key not in self.obj or self.obj[key] is None:
            if optional:
                return None
            raise InputError(f"{self.where}: missing {key!r}")
        return self.obj[key]

    def sub(self, key: str, optional: bool = False) -> "Doc | None":
        v = self._get(key, optional)
        return None if v is None else Doc(v, f"{self.where}.{key}")

    def num(self, key: str, lo: float = -math.inf, hi: float = math.inf, optional: bool = False,
            open_lo: bool = False) -> float | None:
        v = self._get(key, optional)
        if v is None:
            return None
        return number(v, f"{self.where}.{key}", lo, hi, open_lo)

    def int(self, key: str, lo: int | None = None, optional: bool = False) -> int | None:
        v = self._get(key, optional)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int):
            raise InputError(f"{self.where}.{key}: expected an integer, got {v!r}")
        if lo is not None and v < lo:
            raise InputError(f"{self.where}.{key}: {v} is below {lo}")
        return v

    def str(self, key: str, choices=None, optional: bool = False) -> str | None:
        v = self._get(key, optional)
        if v is None:
            return None
        if not isinstance(v, str):
            raise InputError(f"{self.where}.{key}: expected a string, got {v!r}")
        if choices is not None and v not in choices:
            raise InputError(f"{self.where}.{key}: {v!r} is not one of {', '.join(choices)}")
        return v

    def bool(self, key: str, optional: bool = False) -> bool | None:
        v = self._get(key, optional)
        if v is None:
            return None
        if not isinstance(v, bool):
            raise InputError(f"{self.where}.{key}: expected true or false, got {v!r}")
        return v

    def vec(self, key: str, n: int = 3, optional: bool = False) -> np.ndarray | None:
        v = self._get(key, optional)
        if v is None:
            return None
        return vector(v, f"{self.where}.{key}", n)

    def list(self, key: str, optional: bool = False) -> list | None:
        v = self._get(key, optional)
        if v is None:
            return None
        if not isinstance(v, list):
            raise InputError(f"{self.where}.{key}: expected a list, got {type(v).__name__}")
        return v

    def dict(self, key: str, optional: bool = False) -> dict | None:
        v = self._get(key, optional)
        if v is None:
            return None
        if not isinstance(v, dict):
            raise InputError(f"{self.where}.{key}: expected an object, got {type(v).__name__}")
        return v


def number(v: Any, where: str, lo: float = -math.inf, hi: float = math.inf, open_lo: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}: expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise InputError(f"{where}: {v} is not finite")
    if v < lo or v > hi or (open_lo and v == lo):
        raise InputError(f"{where}: {v} is outside [{lo}, {hi}]")
    return v


def vector(v: Any, where: str, n: int = 3) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise InputError(f"{where}: expected {n} numbers, got {v!r}")
    return np.array([number(x, f"{where}[{i}]") for i, x in enumerate(v)])


def matrix(v: Any, where: str, rows: int, cols: int) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != rows:
        raise InputError(f"{where}: expected a {rows}x{cols} matrix")
    return np.stack([vector(r, f"{where}[{i}]", cols) for i, r in enumerate(v)])
