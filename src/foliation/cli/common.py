"""What the subcommands share: exit codes, argument types, outputs, interrupts, progress."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import shutil
import signal
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from foliation.errors import FoliationError
from foliation.fileio import file_kind

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "Interrupted", "number",
           "positive", "OutputTarget", "check_output", "write_output", "interrupts", "progress_printer",
           "PlanningBar"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
"""Solved (or valid); not solved within the budget (or invalid path); bad input."""
EXIT_INTERRUPTED = 128 + signal.SIGINT
"""Stopped by Ctrl-C (SIGINT), 130; stopped by SIGTERM: 143 (128 + the signal number)."""


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread by the handlers :func:`interrupts` installs.

    Attributes:
        signum: the signal received (``SIGINT`` or ``SIGTERM``).
    """

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


# -- argument types -----------------------------------------------------------------------

def number(kind: type = float, *, above: float | None = None, at_least: float | None = None,
           at_most: float | None = None, below: float | None = None) -> Callable[[str], float | int]:
    """An argparse type: a finite number (``kind`` float) or an integer (``kind`` int) in
    range, refused otherwise with a message naming what was expected and what was given
    (``--dt: expected a finite number > 0, got 'nan'``)."""
    bounds = [f"{op} {_fmt(v)}" for op, v in ((">", above), (">=", at_least), ("<=", at_most),
                                             ("<", below)) if v is not None]
    what = " ".join(["an integer" if kind is int else "a finite number", " and ".join(bounds)]).strip()

    def conv(s: str):
        try:
            v = kind(s)
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(f"expected {what}, got {s!r}") from None
        if not ((kind is int or math.isfinite(v))
                and (above is None or v > above) and (at_least is None or v >= at_least)
                and (at_most is None or v <= at_most) and (below is None or v < below)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {s!r}")
        return v
    return conv


def _fmt(v: float) -> str:
    if v == 2 ** 63:
        return "2**63"
    return repr(v) if isinstance(v, float) and not v.is_integer() else str(int(v))


def positive(kind: type = float) -> Callable[[str], float | int]:
    """An argparse type: a finite number (or integer) > 0."""
    return number(kind, above=0)


# -- outputs ------------------------------------------------------------------------------

@dataclass(frozen=True)
class OutputTarget:
    """Where an output goes.

    Attributes:
        path: the file to write: the output itself or, forced, the target of its symbolic
            link.
        stream: ``True`` for a FIFO or a character device (``/dev/null``), written into
            rather than replaced (forced only); ``False`` for a regular file, replaced
            atomically, or a new file.
    """

    path: Path
    stream: bool = False


def check_output(path: str | None, what: str, force: bool = False) -> OutputTarget | None:
    """Where the output ``path`` goes, or :class:`FoliationError` naming the path if it must
    not or cannot be written; ``None`` for no output.

    A regular file is replaced, a new file created in an existing, writable folder. Anything
    else is refused unless ``force``: then a symbolic link is written through (its target
    is replaced, the link stays), a FIFO or character device is written into. A folder, a
    block device or a socket is always refused. Called before any work and again just before
    writing.
    """
    if path is None:
        return None
    if path.endswith(("/", os.sep)) or path in ("", ".", ".."):
        raise FoliationError(f"{what} {path!r} is a folder; give a file name")
    return _target(Path(path), path, what, force, hops=0)


def _target(p: Path, given: str, what: str, force: bool, hops: int) -> OutputTarget:
    try:
        mode = os.lstat(p).st_mode
    except FileNotFoundError:
        _check_folder(p, given, what)
        return OutputTarget(p)
    except OSError as exc:
        raise FoliationError(f"{what} {given!r} cannot be written: {exc.strerror or exc}") from None
    kind = file_kind(mode)
    if stat.S_ISREG(mode):
        _check_folder(p, given, what)
        return OutputTarget(p)
    if stat.S_ISLNK(mode):
        real = Path(os.path.realpath(p))
        if not force:
            raise FoliationError(f"{what} {given!r} is a symbolic link (to {os.readlink(p)!r}); it is "
                                 f"not replaced (--force writes through it, to {str(real)!r})")
        if hops or real == p:
            raise FoliationError(f"{what} {given!r} is a symbolic link that leads to no file (a loop)")
        return _target(real, given, what, force, hops + 1)
    if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
        if not force:
            raise FoliationError(f"{what} {given!r} is a {kind}; it is not replaced (--force writes "
                                 f"into it)")
        return OutputTarget(p, stream=True)
    if stat.S_ISDIR(mode):
        raise FoliationError(f"{what} {given!r} is a folder; give a file name")
    raise FoliationError(f"{what} {given!r} is a {kind}; it is never written")


def _check_folder(p: Path, given: str, what: str) -> None:
    folder = p.parent
    try:
        mode = os.stat(folder).st_mode
    except FileNotFoundError:
        raise FoliationError(f"{what} {given!r} cannot be written: folder {str(folder)!r} does not "
                             f"exist") from None
    except OSError as exc:
        raise FoliationError(f"{what} {given!r} cannot be written: folder {str(folder)!r}: "
                             f"{exc.strerror or exc}") from None
    if not stat.S_ISDIR(mode):
        raise FoliationError(f"{what} {given!r} cannot be written: {str(folder)!r} is a "
                             f"{file_kind(mode)}, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise FoliationError(f"{what} {given!r} cannot be written: folder {str(folder)!r} is not "
                             f"writable")


def write_output(path: str, what: str, force: bool, write: Callable[[Path], None]) -> None:
    """Check the output ``path`` again (:func:`check_output`) and write it with
    ``write(file)``, an atomic writer of a regular file (``write_path_file``, ...).

    A stream (a FIFO or device, forced) gets the bytes ``write`` puts in a temporary file
    of a private folder, which is then removed. Errors become :class:`FoliationError`
    naming the output.
    """
    target = check_output(path, what, force)
    assert target is not None
    try:
        if not target.stream:
            write(target.path)
            return
        with tempfile.TemporaryDirectory(prefix="foliation-") as d:
            tmp = Path(d) / target.path.name
            write(tmp)
            with open(tmp, "rb") as src, open(target.path, "wb") as dst:
                shutil.copyfileobj(src, dst)
    except OSError as exc:
        raise FoliationError(f"cannot write the {what} {path!r}: {exc}") from None


# -- interrupts ---------------------------------------------------------------------------

@contextlib.contextmanager
def interrupts() -> Iterator[None]:
    """SIGINT and SIGTERM raise :class:`Interrupted` in the main thread while inside.

    SIGINT even when the process inherited it ignored (a background job of a script, where
    Python installs no handler of its own); SIGTERM unless it is ignored. The previous
    handlers come back on leaving. Outside the main thread (``main()`` called from a
    thread) nothing changes.
    """
    def stop(signum, frame):
        raise Interrupted(signum)

    old = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous = signal.getsignal(sig)
            if sig == signal.SIGTERM and previous == signal.SIG_IGN:
                continue
            signal.signal(sig, stop)
            old[sig] = previous
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for sig, previous in old.items():
            signal.signal(sig, previous if previous is not None else signal.SIG_DFL)


# -- progress -----------------------------------------------------------------------------

def progress_printer(quiet: bool, time_limit: float | None = None) -> PlanningBar | None:
    """A progress callback drawing a tqdm bar on stderr, or ``None`` (quiet, or stderr is
    not a terminal); close it when planning ends."""
    if quiet or not sys.stderr.isatty():
        return None
    return PlanningBar(time_limit)


class PlanningBar:
    """tqdm's bar fed by a planner's :class:`~foliation.planners.result.Progress` events.

    The bar fills with the planner's clock (seconds, CPU or wall as the options say) up to
    the time limit; iterations, roadmap nodes and connected components follow it. Without
    a time limit it only counts the seconds.
    """

    def __init__(self, time_limit: float | None = None):
        from tqdm import tqdm

        self.bar = tqdm(total=time_limit, unit="s", file=sys.stderr, leave=True,
                        bar_format="{l_bar}{bar}| {n:.1f}/{total:.3g} s{postfix}" if time_limit
                        else "{n:.1f} s{postfix}")

    def __call__(self, ev) -> None:
        self.bar.n = min(ev.elapsed_s, self.bar.total) if self.bar.total else ev.elapsed_s
        self.bar.set_postfix_str(f"{ev.iterations} it, {ev.nodes} nodes, {ev.components} cc")

    def close(self) -> None:
        self.bar.close()
