"""The ``foliation`` command.

Subcommands, one module each: ``solve``, ``campaign`` (many runs into a database, and
reports), ``check``, ``examples``, ``graph``, ``ik`` (inverse
kinematics), ``view`` (web
viewer, extra ``viewer``), ``plot`` (trajectory plots, extra ``plot``), ``export`` (a
trajectory as ROS 2 YAML, MCAP (extra ``export``), CSV or npz), ``schema`` (the JSON
Schema of problem files). Exit codes: 0
solved (or valid), 1 not solved within the budget (or invalid path), 2 bad input, 130
interrupted by Ctrl-C (SIGINT; 143 for SIGTERM). Results go to stdout or to the
``--output`` file, logs and progress to stderr.

``-v/--verbose`` (debug logs) and ``-q/--quiet`` (warnings and errors only, no progress
bar) go before or after the subcommand; ``--version`` prints ``foliation X.Y.Z``.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import logging
import re
import signal
import sys

from foliation import __version__
from foliation.cli.common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK
from foliation.errors import FoliationError

__all__ = ["main", "entry_point", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED"]

log = logging.getLogger("foliation")

SUBCOMMANDS = {name: f"foliation.cli.{name}" for name in
               ("solve", "campaign", "check", "examples", "graph", "view", "plot", "export", "schema",
                "ik")}
"""Subcommand name -> its module, with ``add_parser(subparsers)`` and ``run(args) -> int``;
only the module of the command given is imported (all of them for ``foliation --help``)."""


class _Parser(argparse.ArgumentParser):
    """Every parser of the command, subcommands' too, takes ``-v/--verbose`` and
    ``-q/--quiet``, defaulting to SUPPRESS: a flag given before the subcommand is not reset
    by the subcommand's parser (the top parser sets the defaults). An option a subcommand
    defines with the same flags replaces them there."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("conflict_handler", "resolve")
        super().__init__(*args, **kwargs)
        self.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                          help="debug logs on stderr")
        self.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                          help="warnings and errors only, no progress bar")

    def error(self, message):  # exit 2 with usage, as argparse does, but never a traceback
        self.print_usage(sys.stderr)
        raise _BadInput(f"foliation: error: {_flag_first(message)}")


def _flag_first(message: str) -> str:
    """``argument --output/-o: expected ...`` -> ``--output: expected ...``."""
    m = re.match(r"argument (\S+): ", message)
    if m is None:
        return message
    names = m.group(1).split("/")
    name = next((n for n in names if n.startswith("--")), names[0])
    return f"{name}: {message[m.end():]}"


class _BadInput(Exception):
    pass


def _parser(argv: list[str]) -> argparse.ArgumentParser:
    p = _Parser(prog="foliation", description="Manipulation and motion planning.")
    p.add_argument("--version", action="version", version=f"foliation {__version__}")
    p.set_defaults(verbose=False, quiet=False)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    command = _command(argv)
    for name, module in SUBCOMMANDS.items():
        if command in (None, name):
            importlib.import_module(module).add_parser(sub)
        else:  # only listed among the choices: its options are never parsed
            sub.add_parser(name)
    return p


def _command(argv: list[str]) -> str | None:
    """The subcommand ``argv`` names, or ``None`` (help asked first, or no known command)."""
    for a in argv:
        if a in ("-h", "--help"):
            return None
        if a == "--version":  # no subcommand needed
            return ""
        if not a.startswith("-"):
            return a if a in SUBCOMMANDS else None
    return None


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code (never raises on bad input)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser(argv)
    try:
        args = parser.parse_args(argv)
    except _BadInput as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0)
    if args.verbose and args.quiet:
        print("foliation: error: -v/--verbose and -q/--quiet: give one", file=sys.stderr)
        return EXIT_BAD_INPUT
    level = logging.DEBUG if args.verbose else logging.WARNING if args.quiet else logging.INFO
    logging.basicConfig(level=level, format="foliation: %(message)s", stream=sys.stderr)
    # the level of this call only (main may be called again in one process)
    level_before = log.level
    if args.verbose or args.quiet:
        log.setLevel(level)
    try:
        return importlib.import_module(SUBCOMMANDS[args.command]).run(args)
    except FoliationError as exc:
        print(f"foliation: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # a file that cannot be read or written
        print(f"foliation: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:  # Ctrl-C, or the signals `solve` turns into Interrupted
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"foliation: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return EXIT_INTERRUPTED if signum == signal.SIGINT else 128 + signum
    finally:
        log.setLevel(level_before)


def entry_point() -> None:
    code = main()
    # The process ends: the interpreter's teardown frees what is left (every module, the
    # models) and collects garbage several times over all of it (tens of ms for a solve).
    # Frozen, those objects are freed without the collector walking them again.
    gc.freeze()
    sys.exit(code)
