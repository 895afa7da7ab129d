"""Solve each bundled manipulation problem for several seeds with the command line, as a
user would, and verify every path file with ``foliation check`` (the path constraints of
each segment's transition, leaf from the segment start, and certified collision checks
with the transition's semantics).

    python benchmarks/check_solutions.py                       # the factory problems, 20 seeds
    python benchmarks/check_solutions.py --problems grasp-ball --seeds 5

Writes ``results/check-solutions.json`` and ``.md``: per problem, the runs solved and the
path files ``check`` accepted (a failed check prints its message).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import machine, write  # noqa: E402

PROBLEMS = {"grasp-ball-factory": 30, "grasp-ball-in-box-factory": 60, "ur3-spheres": 60,
            "grasp-ball": 30, "grasp-ball-in-box": 60}
DEFAULT = ["grasp-ball-factory", "grasp-ball-in-box-factory", "ur3-spheres"]


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "foliation", *args], capture_output=True, text=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problems", nargs="*", default=DEFAULT, choices=list(PROBLEMS))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--out", default="check-solutions")
    args = ap.parse_args(argv)
    rows, runs = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for problem in args.problems:
            solved = accepted = 0
            for seed in range(1, args.seeds + 1):
                out = Path(tmp) / f"{problem}-{seed}.json"
                s = cli("solve", problem, "--seed", str(seed), "--time-limit", str(PROBLEMS[problem]),
                        "-o", str(out), "-q")
                ok_solve = s.returncode == 0
                c = cli("check", problem, str(out)) if ok_solve else None
                ok_check = c is not None and c.returncode == 0
                solved += ok_solve
                accepted += ok_check
                msg = (c.stdout + c.stderr).strip() if c is not None else (s.stdout + s.stderr).strip()
                runs.append({"problem": problem, "seed": seed, "solved": ok_solve, "accepted": ok_check,
                             "message": msg})
                print(problem, seed, "solved" if ok_solve else "unsolved",
                      "accepted" if ok_check else f"NOT ACCEPTED: {msg}", flush=True)
            rows.append({"problem": problem, "budget_cpu_s": PROBLEMS[problem], "seeds": args.seeds,
                         "solved": solved, "accepted": accepted})
    table = "\n".join(["| problem | CPU budget (s) | solved | accepted by `check` |", "|---|---|---|---|"]
                      + [f"| {r['problem']} | {r['budget_cpu_s']} | {r['solved']}/{r['seeds']} | "
                         f"{r['accepted']}/{r['solved']} |" for r in rows])
    print(table)
    write(args.out, {"machine": machine(), "rows": rows, "runs": runs}, table)


if __name__ == "__main__":
    main()
