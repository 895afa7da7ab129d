"""``foliation examples``: list the bundled problems."""

from __future__ import annotations

import argparse

from foliation.cli.common import EXIT_OK

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    return sub.add_parser("examples", help="list the bundled examples")


def run(args) -> int:
    from foliation.problems.problem import bundled_examples, load_problem

    for name, path in bundled_examples().items():
        desc = load_problem(path).description
        print(f"{name}\t{desc.splitlines()[0] if desc else ''}")
    return EXIT_OK
