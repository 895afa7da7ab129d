"""What the subcommands share: exit codes, argument types, output checks, progress."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from foliation.errors import FoliationError

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "positive", "check_writable", "progress_printer"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
"""Solved (or valid); not solved within the budget (or invalid path); bad input."""


def positive(kind):
    """An argparse type: a positive number of type ``kind``."""
    def conv(s):
        try:
            v = kind(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {s!r}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"expected a positive number, got {s!r}")
        return v
    return conv


def check_writable(path: str | None, what: str) -> None:
    """Fail before any work if an output file cannot be written."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise FoliationError(f"{what} {path!r} is a folder; give a file name")
    parent = p.parent if str(p.parent) else Path(".")
    probe = parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise FoliationError(f"{what} {path!r} cannot be written (folder {str(probe)!r} is not writable)")


def progress_printer(quiet: bool):
    """A progress callback drawing a live line on stderr, or ``None`` (quiet, or stderr is
    not a terminal)."""
    if quiet or not sys.stderr.isatty():
        return None

    def show(ev):
        sys.stderr.write(f"\r{ev.elapsed_s:7.2f} s  {ev.iterations:7d} it  {ev.nodes:6d} nodes  "
                         f"{ev.components:4d} cc")
        sys.stderr.flush()
    return show
