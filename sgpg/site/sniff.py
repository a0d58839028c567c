"""A mesh file looked at before it is parsed: its first bytes must be what its type says, and what its
header declares must fit in its size, so that an empty, truncated or garbage file is refused in one line
in bounded memory instead of being handed to a parser that reads it all (a 200 MB garbage PLY cost a
parser 1.8 GB before it failed)."""

from __future__ import annotations

import struct
from pathlib import Path

from sgpg.errors import InputError

HEAD = 65536
PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
             "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}


def sniff(path: Path) -> None:
    """Refuse (InputError) a mesh file whose bytes are not of its type; read at most its first 64 KB."""
    path = Path(path)
    size = path.stat().st_size
    if size == 0:
        raise InputError(f"mesh file {path} is empty")
    with open(path, "rb") as f:
        head = f.read(HEAD)
    kind = path.suffix.lower()
    check = {".obj": _obj, ".ply": _ply, ".stl": _stl, ".glb": _glb, ".gltf": _json, ".json": _json,
             ".jsonl": _json}.get(kind)
    if check is not None:
        check(path, head, size)


def _refuse(path: Path, what: str) -> None:
    raise InputError(f"{path} is not a valid {path.suffix.lstrip('.').upper()} file: {what}")


def _obj(path: Path, head: bytes, size: int) -> None:
    if b"\0" in head:
        _refuse(path, "it holds binary data (NUL bytes), an OBJ is text")
    lines = head.split(b"\n")
    if not any(line.lstrip().startswith((b"v ", b"v\t")) for line in lines[:-1] if line):
        _refuse(path, f"no vertex line ('v x y z') in its first {min(size, HEAD) // 1024} KB")


def _ply(path: Path, head: bytes, size: int) -> None:
    if not head.startswith(b"ply"):
        _refuse(path, "it does not start with 'ply'")
    end = head.find(b"end_header")
    if end < 0:
        _refuse(path, f"no end_header in its first {HEAD // 1024} KB")
    text = head[:end].decode("latin-1").splitlines()
    fmt = next((line.split()[1] for line in text if line.startswith("format ")), None)
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        _refuse(path, f"unknown format {fmt!r}")
    body = size - (end + len(b"end_header") + 1)
    need = 0
    count, row = 0, 0
    for line in text + ["element end 0"]:
        words = line.split()
        if words[:1] == ["element"] and len(words) == 3:
            need += count * (row if fmt != "ascii" else 2)
            count, row = _count(path, words[2]), 0
        elif words[:2] == ["property", "list"] and len(words) >= 4:
            row += PLY_SIZES.get(words[2], 1)                 # a list's length field; its items may be 0
        elif words[:1] == ["property"] and len(words) >= 3:
            row += PLY_SIZES.get(words[1], 1)
    if need > body:
        _refuse(path, f"its header declares at least {need:,} bytes of data but {max(body, 0):,} follow (truncated?)")


def _count(path: Path, text: str) -> int:
    try:
        return max(int(text), 0)
    except ValueError:
        _refuse(path, f"element count {text!r} is not a number")
        return 0


def _stl(path: Path, head: bytes, size: int) -> None:
    if head.lstrip().lower().startswith(b"solid") and b"facet" in head:
        return                                                 # ASCII STL
    if size < 84:
        _refuse(path, f"{size} bytes, shorter than a binary STL header")
    (n,) = struct.unpack("<I", head[80:84])
    if 84 + 50 * n != size:
        _refuse(path, f"its header says {n:,} triangles ({84 + 50 * n:,} bytes) but the file has {size:,}")


def _glb(path: Path, head: bytes, size: int) -> None:
    if not head.startswith(b"glTF"):
        _refuse(path, "it does not start with the glTF magic")


def _json(path: Path, head: bytes, size: int) -> None:
    if not head.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"{"):
        _refuse(path, "it does not start with a JSON object")
