"""``foliation check``: certify a path file against its problem
(:func:`foliation.problems.check.check_path`), or a joint CSV (``.csv``, as ``foliation
export --format csv`` writes) against a problem without a constraint graph
(:func:`foliation.problems.check.check_joint_csv`)."""

from __future__ import annotations

import argparse

from foliation.cli.common import EXIT_FAILED, EXIT_OK, number

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    c = sub.add_parser("check", help="re-validate a path file against its problem")
    c.add_argument("problem", help="problem file or bundled example name")
    c.add_argument("pathfile", help="path file written by `foliation solve`, or a joint CSV (.csv: "
                                    "t and one column per joint, as `foliation export --format csv` "
                                    "writes) for a problem without a constraint graph")
    c.add_argument("--min-clearance", type=number(above=0, at_most=1.0), default=1e-6, metavar="M",
                   help="distance (m) under which certification gives up on a pair (default 1e-6: "
                        "below the planners' 1e-4, as a path certified at planning is only known to "
                        "keep a positive distance between its checked configurations)")
    return c


def run(args) -> int:
    from pathlib import Path

    from foliation.problems.check import check_joint_csv, check_path
    from foliation.problems.pathfile import read_path_file
    from foliation.problems.problem import load_problem, resolve_problem

    spec = load_problem(resolve_problem(args.problem))
    if Path(args.pathfile).suffix.lower() == ".csv":
        res = check_joint_csv(spec.build(), args.pathfile, min_clearance=args.min_clearance)
    else:
        doc = read_path_file(args.pathfile)
        problem = spec.build()
        res = check_path(problem, doc, args.pathfile, min_clearance=args.min_clearance)
    print(f"{args.pathfile}: {res.message}")
    return EXIT_OK if res.valid else EXIT_FAILED
