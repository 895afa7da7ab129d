"""``foliation graph``: a picture of a problem's constraint graph (DOT, SVG or HTML)."""

from __future__ import annotations

import argparse
import logging

from foliation.cli.common import EXIT_OK, check_output, write_output
from foliation.errors import FoliationError, ProblemFileError

__all__ = ["add_parser", "run"]

log = logging.getLogger("foliation")


def add_parser(sub) -> argparse.ArgumentParser:
    g = sub.add_parser("graph", help="picture of a problem's constraint graph (DOT, SVG or HTML)")
    g.add_argument("problem", help="problem file or bundled example name (with a graph)")
    g.add_argument("-o", "--output", required=True, help="FILE.dot, FILE.svg or FILE.html")
    g.add_argument("--force", action="store_true",
                   help="write through a symbolic link (to its target), into a FIFO or a device")
    g.add_argument("--stats", help="path file whose per-transition statistics to show")
    g.add_argument("--highlight", help="state to highlight")
    g.add_argument("--no-dot", action="store_true", help="never use Graphviz's dot (pure Python layout)")
    return g


def run(args) -> int:
    from foliation.fileio import write_text_atomic
    from foliation.manipulation.export import to_dot, to_html, to_svg
    from foliation.problems.pathfile import read_path_file
    from foliation.problems.problem import load_problem, resolve_problem

    out = args.output
    if not out.endswith((".dot", ".svg", ".html")):
        raise FoliationError(f"{out}: the output must end with .dot, .svg or .html")
    check_output(out, "output file", args.force)
    spec = load_problem(resolve_problem(args.problem))
    if not spec.is_manipulation:
        raise ProblemFileError("the problem has no constraint graph (neither a `graph` nor a `factory` "
                               "section)", file=str(spec.source) if spec.source else None)
    graph = spec.build().graph
    if args.highlight is not None:
        graph.state(args.highlight)  # raises with close matches
    stats = None
    if args.stats:
        stats = read_path_file(args.stats).get("stats", {}).get("transitions")
    if out.endswith(".dot"):
        text = to_dot(graph, stats, args.highlight)
    elif out.endswith(".svg"):
        text = to_svg(graph, stats, args.highlight, use_dot=not args.no_dot)
    else:
        text = to_html(graph, stats, args.highlight, title=f"{spec.name}: constraint graph",
                       use_dot=not args.no_dot)
    write_output(out, "output file", args.force, lambda p: write_text_atomic(p, text))
    log.info("%s: %d states, %d transitions, %d chains -> %s", spec.name, len(graph.states),
             len(graph.transitions), len(graph.chains), out)
    return EXIT_OK
