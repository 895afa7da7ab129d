"""Planning CPU of `foliation solve` from two source trees, the same seeds interleaved.

    python benchmarks/solve_versions.py --baseline-src /tmp/foliation-4a118a7/src \
        --problem grasp-ball --seeds 20 [--args "--validation certified"]

Each run is a fresh `python -m foliation solve PROBLEM --seed S --no-shortcut` process with
`PYTHONPATH` set to the tree's `src` folder; the planning CPU time is read from the line
the command logs ("solved in X s CPU"), so any tree whose command line has that line can be
compared, however old its Python API. Which tree runs first alternates with the seed.
Prints medians and the ratio new / baseline and writes `results/<out>.{json,md}`.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import fmt, machine, write

HERE = Path(__file__).parent
SOLVED = re.compile(r"solved in ([0-9.]+) s CPU")


def run(src: Path, problem: str, seed: int, args: list[str], out: Path) -> float | None:
    """Planning CPU seconds of one solve, ``None`` when it does not report a solution."""
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, "-m", "foliation", "solve", problem, "--seed", str(seed),
           "--no-shortcut", "-o", str(out), *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    m = SOLVED.search(proc.stderr)
    return float(m.group(1)) if m else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline-src", required=True, help="src folder of the baseline tree")
    ap.add_argument("--src", default=str(HERE.parent / "src"), help="src folder measured (this tree's)")
    ap.add_argument("--problem", default="grasp-ball")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--args", default="", help="extra arguments of `foliation solve`, quoted")
    ap.add_argument("--out", help="results name (default solve-versions-PROBLEM)")
    a = ap.parse_args(argv)
    trees = {"new": Path(a.src).resolve(), "baseline": Path(a.baseline_src).resolve()}
    for name, src in trees.items():
        if not (src / "foliation").is_dir():
            ap.error(f"--{'src' if name == 'new' else 'baseline-src'} {src}: no foliation package there")
    extra = shlex.split(a.args)
    runs: dict[str, list[float | None]] = {k: [] for k in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(1, a.seeds + 1):
            order = list(trees) if seed % 2 else list(reversed(trees))
            for name in order:
                runs[name].append(run(trees[name], a.problem, seed, extra, Path(tmp) / f"{name}.path"))
            print(a.problem, seed, {k: v[-1] for k, v in runs.items()}, file=sys.stderr, flush=True)
    med = {k: float(np.median([x for x in v if x is not None])) if any(x is not None for x in v) else None
           for k, v in runs.items()}
    ratio = med["new"] / med["baseline"] if med["new"] and med["baseline"] else None
    cmdline = "python benchmarks/solve_versions.py " + " ".join(argv if argv is not None else sys.argv[1:])
    table = (f"# `foliation solve {a.problem}` from two trees\n\nCommand: `{cmdline}`\n\n"
             "| tree | solved | planning CPU median (s) |\n|---|---|---|\n"
             + "".join(f"| {k} ({trees[k]}) | {sum(x is not None for x in v)}/{len(v)} | {fmt(med[k])} |\n"
                       for k, v in runs.items())
             + f"\nnew / baseline: {fmt(ratio)}\n")
    payload = {"machine": machine(), "command": cmdline, "problem": a.problem, "args": extra,
               "trees": {k: str(v) for k, v in trees.items()}, "runs": runs, "medians": med, "ratio": ratio}
    out = write(a.out or f"solve-versions-{a.problem}", payload, table)
    print(table)
    print(f"written {out}")


if __name__ == "__main__":
    main()
