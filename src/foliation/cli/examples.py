"""``foliation examples``: list the bundled problems, one a line (name, a tab, the first line
of the file's description), in reading order: motion planning first (``ur5-obstacles``,
then ``ur5-tray`` on a constraint manifold), then the HPP course's manipulation
practicals (the constraint graph by hand, then generated; the ball on the ground, then in a
box), then HPP's harder manipulation benchmarks (one arm, then two). An example not placed
here comes last, by name.
"""

from __future__ import annotations

import argparse

from foliation.cli.common import EXIT_OK

__all__ = ["add_parser", "run", "EXAMPLE_ORDER"]

EXAMPLE_ORDER = (
    "ur5-obstacles", "ur5-tray",
    "grasp-ball", "grasp-ball-factory", "grasp-ball-in-box", "grasp-ball-in-box-factory",
    "ur3-spheres", "ur3-three-spheres", "construction-set", "construction-set-assembly",
)
"""The bundled examples from the simplest to the hardest."""


def add_parser(sub) -> argparse.ArgumentParser:
    return sub.add_parser("examples", help="list the bundled examples, simplest first",
                          description="List the bundled examples with a one-line description: "
                          "motion planning first, then the course's manipulation practicals, "
                          "then the harder manipulation benchmarks.")


def run(args) -> int:
    from foliation.problems.problem import bundled_examples, load_problem

    examples = bundled_examples()
    rank = {name: i for i, name in enumerate(EXAMPLE_ORDER)}
    for name in sorted(examples, key=lambda n: (rank.get(n, len(rank)), n)):
        desc = load_problem(examples[name]).description
        print(f"{name}\t{desc.splitlines()[0] if desc else ''}")
    return EXIT_OK
