"""Reading input files with clear errors, and atomic writes: a file is either absent,
the old one, or the complete new one."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["write_text_atomic", "read_text"]


def read_text(path: str | Path, what: str, error: type[Exception]) -> str:
    """The text of the input file ``path`` (UTF-8), or ``error`` with a message naming the
    file and ``what`` it is (``"problem file"``): missing, unreadable or not text."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{p}: {what} not found") from None
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not a text {what} (UTF-8): {exc}") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what}: {exc}") from None


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # the mode a plain open() would give, not mkstemp's 0600
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
