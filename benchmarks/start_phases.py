"""Where the CPU of one ``foliation solve PROBLEM --no-shortcut`` process goes, by phase.

Run by ``bench_start.py --phases`` (one child per run, ``PYTHONPATH`` at the tree measured);
prints one JSON line. The modules the solve imports (``--modules``, found by a first run of
the same tree) are imported first, each group timed (numpy and pinocchio; the other
libraries; foliation's own modules, their byte-compilation included when the tree has no
byte-code); then ``foliation.cli.main.main`` runs the solve with these functions timed
(``time.process_time``): loading the problem file, building the robot, building the rest
(graph, motions, queries), planning, the solution (re-projected, re-validated segments),
writing the path file; "other" is the rest of ``main`` (arguments, checks, metrics, the
path document, ``numpy.random``). Garbage collection is timed apart by ``gc.callbacks``.
The parent adds the interpreter's teardown (whole-process CPU less this process's CPU when
it prints). A tree whose ``solve`` turns the collector off while it sets up
(``gc.disable()`` in ``foliation/cli/solve.py``) gets the same here during the imports, so
that each tree's phases add up to its own whole process.
"""

from __future__ import annotations

import gc
import time

T_START = time.process_time()

import argparse  # noqa: E402
import contextlib  # noqa: E402
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
from pathlib import Path  # noqa: E402

PHASES: dict[str, float] = {}
GC = {"time": 0.0, "t0": 0.0}


def _gc_callback(phase, info) -> None:
    if phase == "start":
        GC["t0"] = time.process_time()
    else:
        GC["time"] += time.process_time() - GC["t0"]


def _add(label: str, dt: float) -> None:
    PHASES[label] = PHASES.get(label, 0.0) + dt


def _timed(owner, name: str, label: str, classmethod_: bool = False) -> None:
    f = getattr(owner, name)
    f = f.__func__ if classmethod_ else f

    def timed(*a, **k):
        t0 = time.process_time()
        try:
            return f(*a, **k)
        finally:
            _add(label, time.process_time() - t0)
    setattr(owner, name, classmethod(timed) if classmethod_ else timed)


def _collector_off_during_setup() -> bool:
    spec = importlib.util.find_spec("foliation.cli.solve")
    return bool(spec and spec.origin and "gc.disable()" in Path(spec.origin).read_text())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--modules", required=True, help="JSON list of the modules a solve imports")
    ap.add_argument("--problem", default="grasp-ball-factory")
    ap.add_argument("--output", required=True)
    args = ap.parse_args()
    gc.callbacks.append(_gc_callback)
    off = _collector_off_during_setup()
    if off:
        gc.disable()
    mods = json.loads(args.modules)
    groups = [("import numpy + pinocchio (+coal)", ["numpy", "pinocchio"]),
              ("import other libraries (scipy.linalg, networkx, pydantic, yaml, ... as used)",
               [m for m in mods if not m.startswith("foliation")]),
              ("import foliation modules", [m for m in mods if m.startswith("foliation")])]
    for label, names in groups:
        t0 = time.process_time()
        for m in names:
            with contextlib.suppress(ImportError):
                importlib.import_module(m)
        _add(label, time.process_time() - t0)
    gc_imports = GC["time"]
    GC["time"] = 0.0

    import foliation.model.composite as mc
    import foliation.problems.problem as pp
    from foliation.cli.main import main as cli_main

    robot = "build: robot (URDF, meshes)"
    _timed(pp, "load_problem", "load the problem file (YAML, validation)")
    _timed(mc.CompositeRobot, "build", robot, classmethod_=True)
    spec_build = pp.ProblemSpec.build

    def build(self, *a, **k):
        t0, r0 = time.process_time(), PHASES.get(robot, 0.0)
        try:
            return spec_build(self, *a, **k)
        finally:
            _add("build: graph, motions, queries", time.process_time() - t0 - (PHASES.get(robot, 0.0) - r0))
    pp.ProblemSpec.build = build
    # what an older tree does not have is left in "other"
    for module, owner, name, label in (
            ("foliation.manipulation.planner", "ManipulationRRT", "solve", "planning"),
            ("foliation.optimization.solution", None, "solution",
             "solution (re-projected, re-validated segments)"),
            ("foliation.problems.pathfile", None, "write_path_file", "write the path file")):
        try:
            obj = importlib.import_module(module)
            obj = getattr(obj, owner) if owner else obj
            getattr(obj, name)
        except (ImportError, AttributeError):
            continue
        _timed(obj, name, label)
    t_main = time.process_time()
    code = cli_main(["solve", args.problem, "--no-shortcut", "-q", "-o", args.output])
    in_main = time.process_time() - t_main
    timed = sum(v for k, v in PHASES.items() if not k.startswith("import"))
    _add("other (arguments, checks, metrics, path document, numpy.random)", in_main - timed - GC["time"])
    PHASES["garbage collection (imports)"] = gc_imports
    PHASES["garbage collection (solve)"] = GC["time"]
    PHASES["interpreter start (before this script)"] = T_START
    ru = resource.getrusage(resource.RUSAGE_SELF)
    print(json.dumps({"phases": PHASES, "process_cpu_s": ru.ru_utime + ru.ru_stime, "code": code,
                      "collector_off_during_setup": off}))
    if off:  # as this tree's entry point does before the teardown
        gc.freeze()


if __name__ == "__main__":
    main()
