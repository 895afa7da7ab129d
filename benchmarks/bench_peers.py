"""foliation beside its peers: bi-RRT against OMPL RRTConnect and roboplan RRT-Connect on
ur5-obstacles with 0, 5, 20 and 80 random boxes; speed and soundness side by side.

    bash benchmarks/peers/setup_peers.sh          # once: the peers' virtual environments
    python benchmarks/bench_peers.py --seeds 20   # the full table (results/peers.{json,md})
    python benchmarks/bench_peers.py --quick      # 3 seeds, budget 10 s (results/peers-quick.*)
    python benchmarks/bench_peers.py --seeds 20 --baseline-src /tmp/old/src --out peers-old-new
                                                  # foliation's sides from another tree as well

Sides, each a warm worker process answering one JSON line per request
(``benchmarks/peers/protocol.py``), started once and reused for every run:

- ``certified``: foliation bi-RRT, certified path validation (``peers/foliation_worker.py``,
  the foliation tree this interpreter imports, through its public API);
- ``discretized``: foliation bi-RRT, discretized validation, step 0.05;
- ``ompl``: OMPL 2.0.1 RRTConnect at its default resolution, validity checker calling
  ``pinocchio.computeCollisions`` on the model foliation's loader builds from the same
  problem file (``peers/ompl_worker.py``, in the OMPL venv);
- ``roboplan``: roboplan 0.5.0 RRT-Connect (C++, coal, broadphase) on its own scene: the
  same URDF/SRDF, the environment as coal primitives (``peers/roboplan_worker.py``).

VAMP (``vamp-planner``) has no wheel for this platform and its source build downloads its
dependencies: it is not run (``VAMP_NOTE``; README, Peers).

Scenes (``peers/scenes.py``): the bundled ur5-obstacles and the same problem file with 5,
20 and 80 seeded random boxes (``--scene-seed``, nested: the first boxes of the larger
scenes), written to ``benchmarks/peers/scenes/``; start and goal stay collision free.
Runs are interleaved: for each seed, each scene, every side once, in an order that
rotates with the seed, so that all sides see the same load. CPU time
(``time.process_time`` in the worker, around the planner's call only) beside wall time;
medians over the seeds with failures counted at the budget (CPU budget for foliation,
wall-clock time limit for OMPL and roboplan, whose limits are wall clock).

Soundness: every path, ours and the peers', is written as a foliation path file
(waypoints of straight segments, ``foliation.problems.pathfile``) and re-checked by the
function behind ``foliation check`` (``check_path`` on the scene's problem file, certified
collision checks whatever validation planned it); the first path of each side and scene
also goes through the ``foliation check`` command in a fresh process, which must agree. A
refused path is then sampled every 0.002 (path parameter) with ``in_collision`` to tell a
path that really collides from one the certificate could not prove free.

Configuration checks: the CPU cost of one collision check on collision-free configurations
(free in the 80-box scene, hence in all) for foliation's ``CollisionChecker.in_collision``,
the raw ``pinocchio.computeCollisions(..., True)`` loop (what OMPL's checker calls) and
roboplan's ``Scene.hasCollisions``, per scene, repetitions interleaved; and the ratio from
the plain scene to the 80-box one. Before timing, the sides' collision verdicts are
compared on random configurations (how many agree): the sides pose the same scene.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE / "peers"))
from common import fmt, machine, write  # noqa: E402
from scenes import BOX_COUNTS, checked_pairs, environment_primitives, write_scenes  # noqa: E402

import foliation  # noqa: E402
from foliation.collision import CollisionChecker  # noqa: E402
from foliation.model.resources import package_dirs, resolve  # noqa: E402
from foliation.paths.path import PathVector, StraightPath  # noqa: E402
from foliation.problems import load_problem  # noqa: E402
from foliation.problems.check import check_path  # noqa: E402
from foliation.problems.pathfile import path_document, path_from_document, write_path_file  # noqa: E402

SCENE_DIR = HERE / "peers" / "scenes"
ROBOPLAN_VENV = Path(os.environ.get("FOLIATION_PEERS_VENV", Path.home() / ".cache/foliation/peers-venv"))
OMPL_VENV = Path(os.environ.get("FOLIATION_OMPL_VENV", Path.home() / ".cache/foliation/ompl-venv"))
FINE_STEP = 0.002
"""Path parameter step of the sampling that looks for a colliding configuration on a
refused path."""
VAMP_NOTE = ("VAMP RRTC (`vamp-planner`) is not run: PyPI has no wheel of it for this platform, and "
             "building its source release (0.6.4) fails here: its CMake downloads CPM.cmake (and through "
             "it its C++ dependencies) from GitHub, which this machine cannot reach, and finds no Eigen3. "
             "Figures measured on an earlier machine (issue 21, ur5-obstacles, 60 seeds): 60/60 solved, "
             "CPU median 0.43 ms, 7 of 20 paths collision free on the exact meshes (13 penetrate 1-16 mm: "
             "its 40-sphere UR5 does not cover them).")


@dataclass(frozen=True)
class Side:
    """One side of the table: a planner in its own warm worker process."""

    key: str
    label: str
    worker: str
    """Worker kind: ``foliation``, ``ompl`` or ``roboplan``."""
    load: dict
    src: str | None = None
    """foliation ``src`` folder the worker imports (default: this interpreter's)."""


SIDES = (
    Side("certified", "foliation bi-RRT, certified", "foliation", {"validation": "certified"}),
    Side("discretized", "foliation bi-RRT, discretized 0.05", "foliation",
         {"validation": "discretized", "step": 0.05}),
    Side("ompl", "OMPL RRTConnect, default resolution, pinocchio computeCollisions", "ompl", {}),
    Side("roboplan", "roboplan RRT-Connect (C++, coal primitives, broadphase)", "roboplan", {}),
)


class WorkerDied(RuntimeError):
    """A worker process exited while it was asked something (a crash of its planner)."""


class Worker:
    """A warm worker process: one JSON request per line, one JSON answer per line. It
    remembers the scenes it loaded, so that :meth:`restart` can load them again."""

    def __init__(self, name: str, argv: list[str], env: dict):
        self.name, self.argv, self.env = name, argv, env
        self.loads: list[dict] = []
        self._start()

    def _start(self) -> None:
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     env=self.env, bufsize=1)

    def ask(self, req: dict) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        try:
            self.proc.stdin.write(json.dumps(req) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass  # reported below
        line = self.proc.stdout.readline()
        if not line:
            raise WorkerDied(f"worker {self.name} exited (code {self.proc.wait()}) during {req['cmd']}; "
                             "see its stderr above")
        ans = json.loads(line)
        if "error" in ans:
            raise RuntimeError(f"worker {self.name}: {ans['error']}")
        if req["cmd"] == "load":
            self.loads.append(req)
        return ans

    def restart(self) -> None:
        """A new process, with the scenes of the old one loaded again."""
        self.close()
        self._start()
        loads, self.loads = self.loads, []
        for req in loads:
            self.ask(req)

    def close(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            try:
                self.proc.stdin.write('{"cmd": "quit"}\n')
                self.proc.stdin.close()
                self.proc.wait(timeout=30)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()


def foliation_env(src: str | None = None) -> dict:
    """The environment of a process that imports foliation: this interpreter's tree, or
    the ``src`` folder given."""
    src = src or str(Path(foliation.__file__).parent.parent)
    paths = [src, *filter(None, [os.environ.get("PYTHONPATH")])]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(paths))


def foliation_source(src: str | None = None) -> dict:
    """The foliation tree imported (this interpreter's, or ``src``) and its git commit."""
    path = Path(src) / "foliation" if src else Path(foliation.__file__).parent
    info = {"path": str(path), "commit": None, "dirty": None}
    git = ["git", "-C", str(path)]
    rev = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    if rev.returncode == 0:
        info["commit"] = rev.stdout.strip()
        st = subprocess.run([*git, "status", "--porcelain", "--", "."], capture_output=True, text=True)
        info["dirty"] = bool(st.stdout.strip())
    return info


def start_workers(sides) -> dict[str, Worker]:
    """One warm worker process per side."""
    peers = HERE / "peers"
    argv = {"foliation": [sys.executable, str(peers / "foliation_worker.py")],
            "ompl": [str(OMPL_VENV / "bin" / "python"), str(peers / "ompl_worker.py")],
            "roboplan": [str(ROBOPLAN_VENV / "bin" / "python"), str(peers / "roboplan_worker.py")]}
    missing = sorted({s.worker for s in sides if not Path(argv[s.worker][0]).exists()})
    if missing:
        raise SystemExit(f"bench_peers.py: no virtual environment for {', '.join(missing)}; run "
                         "`bash benchmarks/peers/setup_peers.sh` (or leave them out with --sides)")
    return {s.key: Worker(s.key, argv[s.worker], foliation_env(s.src)) for s in sides}


def scene_requests(problem_file: Path, problem) -> dict[str, dict]:
    """What each kind of worker needs to pose a scene."""
    spec = load_problem(problem_file)
    robot = spec.models[0]
    fixed = sorted({problem.robot.model.frames[g.parentFrame].name.split("/", 1)[1]
                    for g in problem.robot.collision_model.geometryObjects
                    if g.parentJoint == 0 and g.name.startswith(robot.name + "/")})
    return {
        "foliation": {"problem_file": str(problem_file)},
        "ompl": {"problem_file": str(problem_file)},
        "roboplan": {"urdf": str(resolve(robot.urdf)), "srdf": str(resolve(robot.srdf)),
                     "package_dirs": [str(d) for d in package_dirs()],
                     "environment": environment_primitives(problem), "fixed_bodies": fixed,
                     "q_init": problem.q_init.tolist(), "q_goal": problem.q_goals[0].tolist()},
    }


def side_key(side: Side, scene: int) -> str:
    return f"{side.key}@{scene}"


def write_and_check(side: Side, scene: int, seed: int, run: dict, problem, problem_file: Path, checker,
                    folder: Path) -> dict:
    """Write the run's path file and re-check it (certified); a refused path is sampled finely."""
    space = problem.space
    qs = [np.asarray(q, dtype=float) for q in run["waypoints"]]
    keep = [qs[0]] + [b for a, b in itertools.pairwise(qs) if space.distance(a, b) > 1e-12]
    if len(keep) == 1:
        keep.append(keep[0].copy())
    path = PathVector(space, [StraightPath(space, a, b) for a, b in itertools.pairwise(keep)])
    stats = {"side": side.label, "cpu_time_s": run["cpu_s"], "wall_time_s": run["wall_s"]}
    doc = path_document(space, problem.name, None, path, problem.q_init, problem.q_goals, sample_step=0.05,
                        seed=seed, problem_file=str(problem_file), extra_stats=stats)
    file = folder / f"{side.key}-{scene}-seed{seed}.json"
    write_path_file(doc, file)
    c0 = time.process_time()
    res = check_path(problem, doc, str(file))
    out = {"path_file": str(file), "valid": res.valid, "message": res.message,
           "check_cpu_s": time.process_time() - c0, "waypoints": len(keep), "length": float(path.length)}
    if not res.valid:
        _, samples = path_from_document(space, doc).sample(FINE_STEP)
        out["fine_samples"] = len(samples)
        out["fine_colliding"] = int(sum(bool(checker.in_collision(q)) for q in samples))
    return out


def cli_check(problem_file: Path, path_file: str) -> int:
    out = subprocess.run([sys.executable, "-m", "foliation", "check", str(problem_file), path_file],
                         capture_output=True, text=True, env=foliation_env())
    return out.returncode


def free_configurations(problem, checker, n: int, rng) -> list[np.ndarray]:
    qs = []
    while len(qs) < n:
        q = problem.space.random(rng)
        if not checker.in_collision(q):
            qs.append(q)
    return qs


def pose_agreement(workers, files, problems, n: int, rng) -> dict:
    """How many random configurations each peer judges as foliation does, per scene."""
    out = {}
    for k, _f in files.items():
        qs = [problems[k].space.random(rng) for _ in range(n)]
        ours = workers["certified"].ask({"cmd": "collisions", "scene": f"certified@{k}",
                                         "qs": [q.tolist() for q in qs]})["in_collision"]
        out[k] = {"configurations": n, "colliding (foliation)": int(sum(ours))}
        for w in ("ompl", "roboplan"):
            if w in workers:
                theirs = workers[w].ask({"cmd": "collisions", "scene": f"{w}@{k}",
                                         "qs": [q.tolist() for q in qs]})["in_collision"]
                out[k][w] = int(sum(a == b for a, b in zip(ours, theirs, strict=False)))
    return out


def time_configuration_checks(workers, files, problems, n: int, repeats: int, rng) -> dict:
    """CPU us of one collision check on free configurations, per scene and checker."""
    top = max(files)
    checker = CollisionChecker(problems[top].robot)
    qs = [q.tolist() for q in free_configurations(problems[top], checker, n, rng)]
    variants = [("foliation in_collision", "certified", {"variant": "in_collision"}),
                ("pinocchio computeCollisions", "certified", {"variant": "raw"})]
    if "roboplan" in workers:
        variants.append(("roboplan hasCollisions", "roboplan", {}))
    free_for = {}  # the peers' verdicts on these configurations, free for foliation
    for k in files:
        free_for[str(k)] = {w: len(qs) - sum(workers[w].ask({"cmd": "collisions", "scene": f"{w}@{k}",
                                                              "qs": qs})["in_collision"])
                            for w in ("ompl", "roboplan") if w in workers}
    samples: dict = {k: {v[0]: [] for v in variants} for k in files}
    for r in range(repeats):
        order = list(files) if r % 2 == 0 else list(reversed(list(files)))
        for k in order:
            for name, w, extra in (variants if r % 2 == 0 else variants[::-1]):
                ans = workers[w].ask({"cmd": "time_checks", "scene": f"{w}@{k}", "qs": qs, "repeats": 1,
                                      **extra})
                samples[k][name].append((ans["cpu_us"], ans["wall_us"]))
    out = {}
    for k in files:
        out[k] = {"pairs": len(checked_pairs(problems[k]))}
        for name, _, _ in variants:
            a = np.array(samples[k][name])
            out[k][name] = {"cpu_us": float(np.median(a[:, 0])), "wall_us": float(np.median(a[:, 1]))}
    return {"configurations": n, "repeats": repeats, "per_scene": out, "free_for_peers": free_for}


def summarize(runs: list[dict], budget: float) -> dict:
    cpu = [r["cpu_s"] if r["solved"] else budget for r in runs]
    wall = [r["wall_s"] if r["solved"] else budget for r in runs]
    solved = [r for r in runs if r["solved"]]
    valid = [r for r in solved if r["check"]["valid"]]
    colliding = [r for r in solved if not r["check"]["valid"] and r["check"].get("fine_colliding", 0) > 0]
    return {"runs": len(runs), "solved": len(solved), "valid": len(valid),
            "refused_colliding": len(colliding),
            "refused_other": len(solved) - len(valid) - len(colliding),
            "cpu_median_s": float(np.median(cpu)), "wall_median_s": float(np.median(wall)),
            "cpu_max_s": float(np.max(cpu)),
            "crashed": sum(bool(r.get("crashed")) for r in runs),
            "cli_agrees": all(r["check"].get("cli_agrees", True) for r in solved)}


def merge(payloads: list[dict]) -> dict:
    """One payload from results files of the same scenes and sides: their runs pooled (the
    summaries recomputed), configuration-check times the median of the files'."""
    first = payloads[0]
    for p in payloads[1:]:
        if any(p[k] != first[k] for k in ("scenes", "sides", "budget_s")):
            raise SystemExit("bench_peers.py --merge: the files differ in scenes, sides or budget")
    out = dict(first)
    out["merged_from"] = [{"date": p["machine"]["date"], "first_seed": p["first_seed"], "seeds": p["seeds"],
                           "command": p["command"], "foliation_source": p["foliation_source"]}
                          for p in payloads]
    out["seeds"] = sum(p["seeds"] for p in payloads)
    out["first_seed"] = min(p["first_seed"] for p in payloads)
    out["elapsed_s"] = sum(p.get("elapsed_s", 0) for p in payloads)
    out["results"] = {}
    for key in first["results"]:
        runs = [r for p in payloads for r in p["results"][key]["runs"]]
        out["results"][key] = {"summary": summarize(runs, first["budget_s"]), "runs": runs}
    cc = [p["configuration_checks"] for p in payloads if p.get("configuration_checks")]
    if cc:
        per = {}
        for k, row in cc[0]["per_scene"].items():
            per[k] = {"pairs": row["pairs"]}
            for name in row:
                if name != "pairs":
                    per[k][name] = {t: float(np.median([c["per_scene"][k][name][t] for c in cc]))
                                    for t in ("cpu_us", "wall_us")}
        out["configuration_checks"] = dict(cc[0], per_scene=per, repeats=sum(c["repeats"] for c in cc))
    return out  # pose agreement: the first file's (every run draws the same configurations)


def _ms(x):
    return fmt(x * 1e3)


def render(payload: dict) -> str:
    m, src = payload["machine"], payload["foliation_source"]
    bs = payload.get("baseline_source")
    pooled = "; ".join(f"`{p['command']}` ({p['date']})" for p in payload.get("merged_from", []))
    lines = [f"# foliation beside its peers ({m['date']}, foliation {src['commit']}"
             f"{' + changes' if src['dirty'] else ''} at {src['path']}, {m['cpus']} CPUs)", "",
             *([f"Baseline tree: {bs['path']} at {bs['commit'] or '? (not a git tree)'}", ""] if bs else []),
             *([f"Pooled from: {pooled}", ""] if pooled else []),
             f"Command: `{payload['command']}` ({payload.get('elapsed_s', 0) / 60:.0f} min; load average "
             f"{payload['load_start'][0]:.1f} at the start, {payload.get('load_end', [0])[0]:.1f} at the "
             "end)",
             "",
             f"{payload['seeds']} seeds (first {payload['first_seed']}), warm processes, runs interleaved "
             f"per seed; budget {payload['budget_s']:g} s (CPU for foliation, wall for OMPL and roboplan); "
             "medians over "
             "all runs with failures at the budget. *Accepted*: paths that `foliation check` (certified) "
             f"accepts; *colliding*: refused paths with a colliding configuration among samples every "
             f"{FINE_STEP:g}; *unproved*: refused with none found (too close to certify, or bounds).", "",
             "| boxes (pairs) | side | solved | CPU median (ms) | wall median (ms) | CPU max (ms) | "
             "CPU / certified | accepted by check | colliding | unproved |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    res = payload["results"]
    for k in payload["scenes"]:
        base = res[f"certified@{k}"]["summary"]["cpu_median_s"] if f"certified@{k}" in res else None
        pairs = payload["configuration_checks"]["per_scene"].get(str(k), {}).get("pairs", "?") \
            if payload.get("configuration_checks") else "?"
        for key in payload["sides"]:
            r = res[f"{key}@{k}"]["summary"]
            ratio = r["cpu_median_s"] / base if base else None
            crashed = f" ({r['crashed']} crashed)" if r.get("crashed") else ""
            lines.append(f"| {k} ({pairs}) | {payload['labels'][key]} | {r['solved']}/{r['runs']}{crashed} | "
                         f"{_ms(r['cpu_median_s'])} | {_ms(r['wall_median_s'])} | {_ms(r['cpu_max_s'])} | "
                         f"{fmt(ratio)} | "
                         f"{r['valid']}/{r['solved']} | {r['refused_colliding']} | {r['refused_other']} |")
    lines += ["", payload.get("vamp", VAMP_NOTE), ""]
    cc = payload.get("configuration_checks")
    if cc:
        per = cc["per_scene"]
        names = [n for n in per[str(payload["scenes"][0])] if n != "pairs"]
        lines += [f"One collision check on a collision-free configuration (CPU us, median of {cc['repeats']} "
                  f"passes over {cc['configurations']} configurations free in every scene):", "",
                  "| boxes | pairs | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
        for k in payload["scenes"]:
            row = per[str(k)]
            cells = " | ".join(fmt(row[n]["cpu_us"]) for n in names)
            lines.append(f"| {k} | {row['pairs']} | {cells} |")
        lo, hi = str(min(payload["scenes"])), str(max(payload["scenes"]))
        if hi != lo:
            ratios = " | ".join(fmt(per[hi][n]["cpu_us"] / per[lo][n]["cpu_us"]) for n in names)
            lines.append(f"| ratio {hi} / {lo} boxes | {per[hi]['pairs']} / {per[lo]['pairs']} | {ratios} |")
        lines.append("")
    agree = payload.get("pose_agreement")
    if agree:
        lines += ["Same scene on every side: random configurations on which each peer's collision verdict is "
                  "foliation's:", "", "| boxes | configurations | colliding (foliation) | OMPL | roboplan |",
                  "|---|---|---|---|---|"]
        for k in payload["scenes"]:
            a = agree[str(k)]
            lines.append(f"| {k} | {a['configurations']} | {a['colliding (foliation)']} | "
                         f"{a.get('ompl', '-')} | {a.get('roboplan', '-')} |")
        lines.append("")
    if cc and cc.get("free_for_peers"):
        free = ", ".join(f"{k} boxes {v.get('ompl', '-')} / {v.get('roboplan', '-')}"
                         for k, v in cc["free_for_peers"].items())
        lines += [f"The {cc['configurations']} configurations free for foliation in every scene are free "
                  f"for OMPL's checker / roboplan's in: {free}.", ""]
    lines += must_show(payload)
    return "\n".join(lines)


def must_show(payload: dict) -> list[str]:
    """The ratios issue 21 asks for, from this run."""
    res, scenes = payload["results"], payload["scenes"]

    def med(side, k):
        r = res.get(f"{side}@{k}")
        return r["summary"]["cpu_median_s"] if r else None

    out = ["Ratios of CPU medians (issue 21, this run):", ""]
    lo, hi = min(scenes), max(scenes)
    rows = [("certified / OMPL", "certified", "ompl", lo, 1.0),
            ("certified / discretized", "certified", "discretized", lo, 2.0)]
    if hi != lo:
        rows.append(("certified / roboplan", "certified", "roboplan", hi, 1.0))
    for what, a, b, k, target in rows:
        x, y = med(a, k), med(b, k)
        if x is not None and y is not None:
            out.append(f"- {what}, {k} boxes: {fmt(x / y)} (target <= {target:g})")
    for side in ("certified", "discretized"):
        for k in scenes:
            x, y = med(side, k), med(f"{side}-baseline", k)
            if x is not None and y is not None:
                out.append(f"- {side}, {k} boxes: this tree / baseline {fmt(x / y)}")
    cc = payload.get("configuration_checks")
    if cc and hi != lo:
        per = cc["per_scene"]
        ours = "foliation in_collision"
        r = per[str(hi)][ours]["cpu_us"] / per[str(lo)][ours]["cpu_us"]
        out.append(f"- one configuration check, {per[str(hi)]['pairs']} / {per[str(lo)]['pairs']} pairs: "
                   f"{fmt(r)} (target < 3)")
    mine = [res[f"{s}@{k}"]["summary"] for s in ("certified", "discretized") for k in scenes
            if f"{s}@{k}" in res]
    cert = [res[f"certified@{k}"]["summary"] for k in scenes if f"certified@{k}" in res]
    if mine:
        out.append(f"- foliation's paths accepted by `foliation check`: {sum(r['valid'] for r in mine)} of "
                   f"{sum(r['solved'] for r in mine)} (certified: {sum(r['valid'] for r in cert)} of "
                   f"{sum(r['solved'] for r in cert)})")
    agrees = all(r["summary"]["cli_agrees"] for r in res.values())
    out.append(f"- the `foliation check` command agreed with the in-process check on every path it re-ran: "
               f"{'yes' if agrees else 'NO'}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="3 seeds, budget 10 s")
    ap.add_argument("--seeds", type=int, help="number of seeds (default 20)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--budget", type=float, help="seconds per run (default 30; 10 with --quick)")
    ap.add_argument("--scenes", type=int, nargs="*", default=list(BOX_COUNTS), help="box counts")
    ap.add_argument("--scene-seed", type=int, default=0, help="seed of the random boxes")
    ap.add_argument("--sides", nargs="*", default=[s.key for s in SIDES],
                    help=f"among {', '.join(s.key for s in SIDES)}")
    ap.add_argument("--configs", type=int, help="free configurations timed per check (default 300)")
    ap.add_argument("--repeats", type=int, help="passes of the check timing (default 7)")
    ap.add_argument("--baseline-src", help="also run foliation's sides from this tree's src folder "
                    "(say a worktree of an older commit), interleaved with the others")
    ap.add_argument("--paths", help="folder for the path files (default: a new temporary folder)")
    ap.add_argument("--out", help="results name (default peers, or peers-quick)")
    ap.add_argument("--render", metavar="JSON", help="only rewrite the .md of a results file from its JSON")
    ap.add_argument("--merge", nargs="+", metavar="JSON",
                    help="pool the runs of results files of the same scenes and sides (other seeds) into "
                         "--out: medians over all their runs")
    args = ap.parse_args(argv)
    if args.merge:
        if not args.out:
            ap.error("--merge needs --out")
        payload = merge([json.loads(Path(f).read_text()) for f in args.merge])
        payload["command"] = " ".join(["python", "benchmarks/bench_peers.py",
                                       *(argv if argv is not None else sys.argv[1:])])
        print(write(args.out, payload, render(payload)))
        return 0
    if args.render:
        src = Path(args.render)
        payload = json.loads(src.read_text())
        payload["vamp"] = VAMP_NOTE
        print(write(src.stem, payload, render(payload)))
        return 0
    seeds = args.seeds or (3 if args.quick else 20)
    budget = args.budget or (10.0 if args.quick else 30.0)
    n_cfg = args.configs or (100 if args.quick else 300)
    repeats = args.repeats or (3 if args.quick else 7)
    sides = [s for s in SIDES if s.key in args.sides]
    unknown = set(args.sides) - {s.key for s in SIDES}
    if unknown or "certified" not in args.sides:
        ap.error(f"--sides: unknown {sorted(unknown)}" if unknown else
                 "--sides needs certified (the reference)")
    if args.baseline_src:
        base = str(Path(args.baseline_src).resolve())
        commit = foliation_source(base)["commit"] or Path(base).parent.name  # not a git tree: its folder
        sides += [Side(f"{s.key}-baseline", f"{s.label} (baseline {commit})", s.worker, s.load, base)
                  for s in sides if s.worker == "foliation"]
    folder = Path(args.paths) if args.paths else Path(tempfile.mkdtemp(prefix="foliation-peers-"))
    folder.mkdir(parents=True, exist_ok=True)
    cmdline = " ".join(["python", "benchmarks/bench_peers.py", *(argv if argv is not None else sys.argv[1:])])

    t_start = time.perf_counter()
    files = write_scenes(SCENE_DIR, tuple(sorted(set(args.scenes))), seed=args.scene_seed)
    problems = {k: load_problem(f).build() for k, f in files.items()}  # the file's validation: certified
    checkers = {k: CollisionChecker(p.robot) for k, p in problems.items()}
    workers = start_workers(sides)
    payload = {"machine": machine(), "foliation_source": foliation_source(), "command": cmdline,
               "seeds": seeds, "first_seed": args.first_seed, "budget_s": budget, "scenes": list(files),
               "scene_seed": args.scene_seed, "scene_files": {str(k): str(f) for k, f in files.items()},
               "sides": [s.key for s in sides], "labels": {s.key: s.label for s in sides},
               "baseline_source": foliation_source(sides[-1].src) if args.baseline_src else None,
               "path_files": str(folder), "vamp": VAMP_NOTE, "load_start": os.getloadavg(), "results": {}}
    try:
        for k, f in files.items():
            reqs = scene_requests(f, problems[k])
            for s in sides:
                workers[s.key].ask({"cmd": "load", "scene": side_key(s, k), **reqs[s.worker], **s.load})
        rng = np.random.default_rng(12345)
        payload["pose_agreement"] = {str(k): v for k, v in
                                     pose_agreement(workers, files, problems, n_cfg * 10, rng).items()}
        print("pose agreement:", json.dumps(payload["pose_agreement"]), flush=True)
        cc = time_configuration_checks(workers, files, problems, n_cfg, repeats, rng)
        cc["per_scene"] = {str(k): v for k, v in cc["per_scene"].items()}
        payload["configuration_checks"] = cc
        print("configuration checks:", json.dumps(cc["per_scene"]), flush=True)
        runs: dict[str, list] = {side_key(s, k): [] for s in sides for k in files}
        cli_done: set[str] = set()
        for i, seed in enumerate(range(args.first_seed, args.first_seed + seeds)):
            for j, k in enumerate(files):
                shift = (i + j) % len(sides)
                for s in sides[shift:] + sides[:shift]:
                    key = side_key(s, k)
                    try:
                        req = {"cmd": "plan", "scene": key, "seed": seed, "budget": budget}
                        run = workers[s.key].ask(req)
                    except WorkerDied as exc:  # a crash is a failure of that side; go on with a new process
                        print(f"bench_peers.py: {exc}; restarting it", file=sys.stderr, flush=True)
                        run = {"solved": False, "cpu_s": budget, "wall_s": budget, "crashed": True,
                               "message": str(exc), "waypoints": []}
                        workers[s.key].restart()
                    run["seed"] = seed
                    if run["solved"]:
                        run["check"] = write_and_check(s, k, seed, run, problems[k], files[k], checkers[k],
                                                       folder)
                        if key not in cli_done:
                            cli_done.add(key)
                            code = cli_check(files[k], run["check"]["path_file"])
                            run["check"]["cli_exit"] = code
                            run["check"]["cli_agrees"] = (code == 0) == run["check"]["valid"]
                    del run["waypoints"]
                    runs[key].append(run)
                    c = run.get("check", {})
                    print(f"seed {seed} boxes {k:>2} {s.key:<20} solved {run['solved']!s:<5} "
                          f"cpu {run['cpu_s'] * 1e3:9.1f} ms  wall {run['wall_s'] * 1e3:9.1f} ms  "
                          f"check {c.get('valid', '-')!s:<5} {c.get('message', '')[:70]}", flush=True)
        for key, rs in runs.items():
            payload["results"][key] = {"summary": summarize(rs, budget), "runs": rs}
    finally:
        for w in workers.values():
            w.close()
    payload["load_end"] = os.getloadavg()
    payload["elapsed_s"] = time.perf_counter() - t_start
    table = render(payload)
    out = write(args.out or ("peers-quick" if args.quick else "peers"), payload, table)
    print(table)
    print(f"\nwritten {out}; path files in {folder}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
