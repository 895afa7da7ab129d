"""Point clouds read from files, for obstacles given as clouds (turned into octrees).

Formats, told apart by the file's extension:

* ``.ply``: ``ascii`` or ``binary_little_endian``, a ``vertex`` element with ``x``, ``y``,
  ``z`` properties (other properties and elements are skipped; list properties only after
  the vertex element);
* ``.pcd``: ``DATA ascii`` with ``x y z`` fields;
* ``.npy``: a float array of shape ``(N, 3)``.

Every point must be finite; a cloud has at least one point and at most
:data:`MAX_POINTS`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from foliation.errors import ModelError

__all__ = ["MAX_POINTS", "read_point_cloud"]

MAX_POINTS = 10_000_000
"""Most points of one cloud."""

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_MAX_HEADER_LINES = 1000


def read_point_cloud(path: str | Path) -> np.ndarray:
    """The points of a cloud file, shape ``(N, 3)``, float64, metres.

    Raises:
        ModelError: unreadable file, unknown extension, malformed content, no point,
            more than :data:`MAX_POINTS` points or a point that is not finite; the
            message names the file.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    try:
        if suffix == ".npy":
            pts = _read_npy(p)
        elif suffix == ".ply":
            pts = _read_ply(p)
        elif suffix == ".pcd":
            pts = _read_pcd(p)
        else:
            raise ModelError(f"{p}: unknown point cloud format {suffix or '(no extension)'!r}; "
                             "expected .ply, .pcd or .npy")
    except OSError as exc:
        raise ModelError(f"{p}: cannot read point cloud: {exc.strerror or exc}") from None
    except (ValueError, UnicodeDecodeError, EOFError) as exc:
        raise ModelError(f"{p}: malformed point cloud: {exc}") from None
    if pts.shape[0] == 0:
        raise ModelError(f"{p}: the point cloud has no point")
    if not np.all(np.isfinite(pts)):
        bad = int(np.nonzero(~np.all(np.isfinite(pts), axis=1))[0][0])
        raise ModelError(f"{p}: point {bad} of the cloud is not finite: {pts[bad].tolist()}")
    return pts


def _check_count(p: Path, n: int) -> None:
    if n > MAX_POINTS:
        raise ModelError(f"{p}: the point cloud has {n} points; at most {MAX_POINTS} are read")


def _read_npy(p: Path) -> np.ndarray:
    with p.open("rb") as f:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(f)
        else:
            shape, _, dtype = np.lib.format.read_array_header_2_0(f)
        if len(shape) != 2 or shape[1] != 3 or dtype.kind not in "fiu":
            raise ModelError(f"{p}: expected an array of numbers of shape (N, 3), got shape "
                             f"{tuple(shape)} of {dtype}")
        _check_count(p, shape[0])
    return np.asarray(np.load(p, allow_pickle=False), dtype=float).reshape(-1, 3)


def _header(f, p: Path, first: bytes, end: tuple[bytes, ...]) -> list[str]:
    """Header lines of a PLY or PCD file, up to and including the line starting with one
    of ``end``."""
    lines = []
    for _ in range(_MAX_HEADER_LINES):
        raw = f.readline()
        if not raw:
            raise ModelError(f"{p}: header ends before its last line ({end[0].decode()})")
        line = raw.decode("ascii").strip()
        lines.append(line)
        if raw.startswith(end):
            if not lines[0].startswith(first.decode()):
                raise ModelError(f"{p}: expected the file to start with {first.decode()!r}")
            return lines
    raise ModelError(f"{p}: header longer than {_MAX_HEADER_LINES} lines")


def _read_ply(p: Path) -> np.ndarray:
    with p.open("rb") as f:
        magic = f.readline()
        if magic.strip() != b"ply":
            raise ModelError(f"{p}: not a PLY file (first line {magic[:20]!r})")
        lines = ["ply", *_header(f, p, b"format", (b"end_header",))]
        fmt, n, props, before = None, None, [], 0
        element = None
        for line in lines[1:]:
            words = line.split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "format":
                fmt = words[1] if len(words) > 1 else None
            elif words[0] == "element":
                element = words[1] if len(words) > 1 else None
                if element == "vertex":
                    n = int(words[2])
                elif n is None:
                    before += 1
            elif words[0] == "property" and element == "vertex":
                if words[1] == "list":
                    raise ModelError(f"{p}: list property {words[-1]!r} in the vertex element")
                if words[1] not in _PLY_TYPES:
                    raise ModelError(f"{p}: unknown PLY property type {words[1]!r}")
                props.append((words[2], _PLY_TYPES[words[1]]))
        if n is None:
            raise ModelError(f"{p}: no vertex element")
        if before:
            raise ModelError(f"{p}: the vertex element must be the first element")
        names = [name for name, _ in props]
        if not all(c in names for c in "xyz"):
            raise ModelError(f"{p}: the vertex element needs x, y and z properties, has "
                             f"{', '.join(names) or 'none'}")
        _check_count(p, n)
        if fmt == "ascii":
            rows = np.loadtxt(f, dtype=float, max_rows=n, ndmin=2) if n else np.zeros((0, len(props)))
            if rows.shape != (n, len(props)):
                raise ModelError(f"{p}: expected {n} vertex rows of {len(props)} numbers, got "
                                 f"{rows.shape[0]} rows of {rows.shape[1] if rows.ndim == 2 else 0}")
            return rows[:, [names.index(c) for c in "xyz"]].astype(float)
        if fmt == "binary_little_endian":
            dtype = np.dtype([(name, "<" + t) for name, t in props])
            data = np.frombuffer(f.read(n * dtype.itemsize), dtype=dtype)
            if data.shape[0] != n:
                raise ModelError(f"{p}: expected {n} vertices, the file holds {data.shape[0]}")
            return np.column_stack([data[c].astype(float) for c in "xyz"])
        raise ModelError(f"{p}: PLY format {fmt!r} not read; expected ascii or binary_little_endian")


def _read_pcd(p: Path) -> np.ndarray:
    with p.open("rb") as f:
        lines = _header(f, p, b"", (b"DATA",))
        fields: list[str] = []
        counts: list[int] = []
        n = None
        data = ""
        for line in lines:
            words = line.split()
            if not words or words[0].startswith("#"):
                continue
            key = words[0].upper()
            if key == "FIELDS":
                fields = words[1:]
            elif key == "COUNT":
                counts = [int(c) for c in words[1:]]
            elif key == "POINTS":
                n = int(words[1])
            elif key == "DATA":
                data = words[1] if len(words) > 1 else ""
        if data != "ascii":
            raise ModelError(f"{p}: PCD DATA {data!r} not read; expected ascii")
        if not all(c in fields for c in "xyz"):
            raise ModelError(f"{p}: the PCD fields need x, y and z, have {', '.join(fields) or 'none'}")
        if n is None:
            raise ModelError(f"{p}: no POINTS line")
        _check_count(p, n)
        counts = counts or [1] * len(fields)
        if len(counts) != len(fields):
            raise ModelError(f"{p}: COUNT has {len(counts)} entries for {len(fields)} fields")
        columns = np.cumsum([0, *counts])
        width = int(columns[-1])
        rows = np.loadtxt(f, dtype=float, max_rows=n, ndmin=2) if n else np.zeros((0, width))
        if rows.shape != (n, width):
            raise ModelError(f"{p}: expected {n} rows of {width} numbers, got {rows.shape[0]} rows")
        return rows[:, [int(columns[fields.index(c)]) for c in "xyz"]].astype(float)
