"""Reading input files with clear errors, and atomic writes: a file is either absent,
the old one, or the complete new one."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import stat
import tempfile
from pathlib import Path
from typing import Any

import yaml

from foliation.errors import FoliationError

__all__ = ["MAX_DEPTH", "MAX_FILE_BYTES", "MAX_INT_DIGITS", "OutputError", "file_kind", "load_json",
           "load_yaml", "read_text", "write_bytes_atomic", "write_text_atomic"]

MAX_DEPTH = 32
"""Deepest nesting of lists and mappings an input document may have."""
MAX_INT_DIGITS = 40
"""Most digits an integer of an input document may have."""
MAX_FILE_BYTES = 256 * 2**20
"""Largest input file read (256 MiB)."""


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 numbers (``1e-4`` is a number, not a string)
    and duplicate keys refused."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"a key is a plain value, got {type(key).__name__}", key_node.start_mark) from None
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"duplicate key {key!r} (first at line {seen[key].line + 1})", key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep)


    def construct_yaml_int(self, node):
        digits = sum(c.isdigit() for c in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of {digits} digits (at most {MAX_INT_DIGITS})", node.start_mark)
        return super().construct_yaml_int(node)


    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep)
        except (ValueError, IndexError, KeyError, AttributeError, TypeError, OverflowError) as exc:
            # a scalar that its tag's constructor cannot read: `2001-02-30` (a date),
            # `!!float ''`, `!!int 0x`, `!!bool maybe`, `!!timestamp x`; the mark names the line
            raise yaml.constructor.ConstructorError(
                None, None, f"cannot read {str(node.value)[:40]!r} as {node.tag.rsplit(':', 1)[-1]}: {exc}",
                node.start_mark) from None


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)

# floats without a dot (1e-4, 5E3), which YAML 1.1 reads as strings
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"), list("-+0123456789"))


def load_yaml(text: str, path: str | Path, error: type[Exception]) -> Any:
    """The document of the YAML ``text`` read from ``path``, or ``error`` naming the file
    and the line."""
    try:
        doc = yaml.load(text, Loader=_Loader)
    except RecursionError:
        raise error(f"{path}: invalid YAML: nested deeper than {MAX_DEPTH} levels") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        what = exc.problem or exc.context or "malformed"
        raise error(f"{path}: invalid YAML: {at}{what}") from None
    except yaml.YAMLError as exc:
        raise error(f"{path}: invalid YAML: {' '.join(str(exc).split())}") from None
    _check_depth(doc, path, "YAML", error)
    return doc


def load_json(text: str, path: str | Path, error: type[Exception]) -> Any:
    """The document of the JSON ``text`` read from ``path``, or ``error`` naming the file:
    invalid JSON, nesting deeper than :data:`MAX_DEPTH`, an integer of more than
    :data:`MAX_INT_DIGITS` digits, or a duplicate key."""
    def integer(s: str) -> int:
        digits = len(s.lstrip("-"))
        if digits > MAX_INT_DIGITS:
            raise ValueError(f"an integer of {digits} digits (at most {MAX_INT_DIGITS})")
        return int(s)

    def mapping(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in pairs:
            if k in out:
                raise ValueError(f"duplicate key {k!r}")
            out[k] = v
        return out

    try:
        doc = json.loads(text, parse_int=integer, object_pairs_hook=mapping)
    except RecursionError:
        raise error(f"{path}: invalid JSON: nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as exc:
        raise error(f"{path}: invalid JSON: {exc}") from None
    _check_depth(doc, path, "JSON", error)
    return doc


def _check_depth(doc: Any, path: str | Path, what: str, error: type[Exception]) -> None:
    stack = [(doc, 1)]
    while stack:
        obj, depth = stack.pop()
        if isinstance(obj, (dict, list)):
            if depth > MAX_DEPTH:
                raise error(f"{path}: invalid {what}: nested deeper than {MAX_DEPTH} levels")
            stack.extend((v, depth + 1) for v in (obj.values() if isinstance(obj, dict) else obj))


def read_text(path: str | Path, what: str, error: type[Exception]) -> str:
    """The text of the input file ``path`` (UTF-8), or ``error`` with a message naming the
    file and ``what`` it is (``"problem file"``): missing, unreadable, not text, or larger
    than :data:`MAX_FILE_BYTES`."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:
            raise error(f"{p}: {what} larger than {MAX_FILE_BYTES // 2**20} MiB")
        return data.decode("utf-8")
    except FileNotFoundError:
        raise error(f"{p}: {what} not found") from None
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not a text {what} (UTF-8): {exc}") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what}: {exc}") from None


class OutputError(FoliationError, OSError):
    """An output that must not or cannot be written: the name is taken by something that
    is not a regular file (a folder, a symbolic link, a FIFO, a device, a socket), or its
    folder cannot take a new file."""


def file_kind(mode: int) -> str:
    """What a ``stat`` mode says the file is: ``"regular file"``, ``"folder"``,
    ``"symbolic link"``, ``"FIFO"``, ``"character device"``, ``"block device"``,
    ``"socket"`` (or ``"special file"``)."""
    for test, kind in ((stat.S_ISREG, "regular file"), (stat.S_ISDIR, "folder"),
                       (stat.S_ISLNK, "symbolic link"), (stat.S_ISFIFO, "FIFO"),
                       (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"),
                       (stat.S_ISSOCK, "socket")):
        if test(mode):
            return kind
    return "special file"


def _refuse_non_regular(p: Path) -> None:
    """Raise :class:`OutputError` unless ``p`` is absent or a regular file (a symbolic
    link is not followed: it would be replaced, so it is refused)."""
    try:
        mode = os.lstat(p).st_mode
    except FileNotFoundError:
        return
    if not stat.S_ISREG(mode):
        raise OutputError(f"{p}: is a {file_kind(mode)}; only a regular file is replaced")


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` (UTF-8) through a temporary file in the same folder and a
    rename: the file is either the old one or the complete new one, and no temporary file
    is left behind, whatever happens (an error, Ctrl-C).

    Only a regular file is replaced: ``path`` naming a folder, a symbolic link, a FIFO, a
    device or a socket raises :class:`OutputError` (checked before writing and again just
    before the rename). A missing folder is created.

    Raises:
        OutputError: ``path`` is not a regular file, or its folder cannot take a new file.
        OSError: the write itself failed (disk full, ...); the old file stays whole.
    """
    write_bytes_atomic(path, text.encode("utf-8"))


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` as :func:`write_text_atomic` writes text."""
    p = Path(path)
    _refuse_non_regular(p)
    fd, tmp = -1, None
    try:
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            with _signals_held():  # a Ctrl-C cannot fall between creating and naming the temporary
                fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
        except OSError as exc:
            raise OutputError(f"{p}: cannot create a file in folder {str(p.parent)!r}: "
                              f"{exc.strerror or exc}") from None
        os.fchmod(fd, 0o666 & ~_umask())  # the mode a plain open() would give, not mkstemp's 0600
        with os.fdopen(fd, "wb") as f:
            fd = -1  # closed by the file object from now on
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        _refuse_non_regular(p)  # again: something may have taken the name meanwhile
        os.replace(tmp, p)
    except BaseException:
        if fd >= 0:
            with contextlib.suppress(OSError):
                os.close(fd)
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back (delivered on leaving) where the platform allows."""
    held = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (AttributeError, OSError, ValueError):  # no pthread_sigmask (Windows)
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
