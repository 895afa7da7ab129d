"""A fuzzing campaign of foliation's input files: N mutated problem files, N mutated path files.

    PYTHONPATH=src python benchmarks/fuzz_inputs.py --problem-files 5000 --path-files 5000 --jobs 2

Each case is a mutated file (the engine of ``tests/fuzz/``, driven by a
:class:`random.Random` seeded with ``SEED:KIND:INDEX``, so any case can be made again with
``--replay KIND:INDEX``):

* a problem file is read and built in the worker (``load_problem(f).build()``), then, unless
  ``--no-solve``, given to the command line: ``foliation check F PATHFILE`` (the bases that
  have a path file under ``tests/data/fuzz/``), ``foliation graph F -o g.dot --no-dot``
  (manipulation problems), and for a fraction (``--solve-fraction``) of the others
  ``foliation solve F --time-limit 0.5``;
* a path file is checked in the worker (``check_path(problem, read_path_file(f))``) and
  through ``foliation check PROBLEM F`` (and ``foliation graph grasp-ball --stats F``).

The commands run in the worker through ``foliation.cli.main.main`` (``--subprocess``: as
``python -m foliation``, much slower). Each case has a time limit (``--timeout``): a worker
that does not answer is killed and replaced. Models are loaded once per worker
(``tests/fuzz/oracle.py: model_cache``; ``--no-model-cache`` to read them each time).

The summary gives the counts by outcome and exit code, the tracebacks grouped by crash
site (the deepest frame, and the deepest frame in foliation), the error messages that do
not name their file or lack a key path, and the timeouts. The script exits 1 when it found
a traceback, an exit code outside {0, 1, 2}, a timeout or a worker that died (``--strict``:
also a message without its file or key path).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import random
import signal
import sys
import tempfile
import time
from collections import Counter, defaultdict
from contextlib import nullcontext, suppress
from multiprocessing.connection import wait
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fuzz.mutate import PATH_FIXTURES, RandomChooser, load_bases, mutate_path, mutate_problem  # noqa: E402
from fuzz.oracle import (  # noqa: E402
    CATEGORIES,
    Finding,
    judge_cli,
    judge_path,
    judge_problem,
    model_cache,
    path_commands,
    problem_commands,
    run_cli,
    run_cli_subprocess,
)

import foliation  # noqa: E402

FAILING = ("traceback", "stderr-traceback", "bad-exit", "timeout", "died")
MESSAGES = ("no-file", "no-key-path", "other-error", "no-message")


def _args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--problem-files", type=int, default=200, metavar="N", help="mutated problem files")
    p.add_argument("--path-files", type=int, default=200, metavar="N", help="mutated path files")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=1, help="worker processes")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds per case before the worker is killed")
    p.add_argument("--no-solve", action="store_true",
                   help="problem files: only load_problem(...).build() in the worker, no command")
    p.add_argument("--solve-fraction", type=float, default=0.2,
                   help="problem files without a path file: fraction also run through "
                   "`foliation solve --time-limit 0.5` (default 0.2)")
    p.add_argument("--subprocess", action="store_true",
                   help="run the commands as `python -m foliation` subprocesses")
    p.add_argument("--no-model-cache", action="store_true", help="read the models for every build")
    p.add_argument("--examples", type=int, default=2, help="examples shown per group (default 2)")
    p.add_argument("--strict", action="store_true",
                   help="also exit 1 on messages without their file or key path")
    p.add_argument("--out", metavar="NAME",
                   help="also write results/NAME.json and results/NAME.md (grouped findings)")
    p.add_argument("--log", metavar="FILE",
                   help="append each result to FILE (JSON lines); the cases already in it are not "
                   "run again, so that a stopped campaign goes on where it stopped")
    p.add_argument("--replay", metavar="KIND:INDEX",
                   help="write the mutated file of one case (problem:12, path:7) and run it here")
    p.add_argument("--replay-to", metavar="FILE", help="where --replay writes the file")
    return p.parse_args(argv)


# -- one case (in a worker) -----------------------------------------------------------------
class _Worker:
    """What a worker keeps between cases: the base documents, the built problems, a folder."""

    def __init__(self, opts: argparse.Namespace) -> None:
        self.opts = opts
        self.problems, self.paths = load_bases()
        self.folder = Path(tempfile.mkdtemp(prefix="foliation-fuzz-"))
        self._built: dict = {}

    def built(self, name: str):
        if name not in self._built:
            from foliation.problems import bundled_examples, load_problem

            self._built[name] = load_problem(bundled_examples()[name]).build()
        return self._built[name]

    def run(self, kind: str, index: int) -> dict:
        t0 = time.perf_counter()
        m = make_mutant(kind, index, self.opts.seed, self.problems, self.paths)
        case = f"{kind}:{index} {m.describe()}"
        f = self.folder / (f"mutant-{kind}{m.suffix}")
        f.write_bytes(m.text)
        if self.opts.subprocess:
            env = dict(os.environ, PYTHONPATH=os.pathsep.join(
                [str(Path(foliation.__file__).parent.parent), os.environ.get("PYTHONPATH", "")]))

            def runner(argv):
                return run_cli_subprocess(argv, self.opts.timeout / 2, env)
        else:
            runner = run_cli
        files = [f]
        if kind == "problem":
            api, findings = judge_problem(f, case)
            cmds = []
            if m.base in PATH_FIXTURES:  # `check` may rightly name the path file it is given
                files.append(PATH_FIXTURES[m.base])
            if not self.opts.no_solve:
                draw = random.Random(f"{self.opts.seed}:solve:{index}").random()
                solve = m.base not in PATH_FIXTURES and draw < self.opts.solve_fraction
                cmds = problem_commands(m, f, self.folder, solve)
        else:
            api, findings = judge_path(self.built(m.base), f, case)
            cmds = path_commands(m, f, self.folder)
        cli = {}
        for argv in cmds:
            outcome, found = judge_cli(argv, files, case, run=runner)
            cli[argv[0]] = outcome
            findings += found
        return {"kind": kind, "index": index, "base": m.base, "api": api, "cli": cli,
                "findings": [x.as_dict() for x in findings], "seconds": time.perf_counter() - t0}


def make_mutant(kind: str, index: int, seed: int, problems: dict, paths: dict):
    ch = RandomChooser(random.Random(f"{seed}:{kind}:{index}"))
    return mutate_problem(ch, problems) if kind == "problem" else mutate_path(ch, paths)


def _worker_main(conn, opts: argparse.Namespace) -> None:
    w = _Worker(opts)
    with nullcontext() if opts.no_model_cache else model_cache():
        for name in PATH_FIXTURES:  # built before the first case, outside its time limit
            w.built(name)
        conn.send("ready")
        while True:
            task = conn.recv()
            if task is None:
                return
            try:
                res = w.run(*task)
            except Exception:  # the engine's own failure, not foliation's
                import traceback

                res = {"kind": task[0], "index": task[1], "base": "", "api": "engine-error", "cli": {},
                       "seconds": 0.0, "findings": [], "engine_error": traceback.format_exc()}
            conn.send(res)


# -- the pool -------------------------------------------------------------------------------
class _Slot:
    def __init__(self, ctx, opts) -> None:
        self.parent, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, opts), daemon=True)
        self.proc.start()
        child.close()
        self.task: tuple | None = None
        self.started = 0.0

    def ready(self, timeout: float = 300.0) -> None:
        """Wait until the worker has started (imports, the problems of the path files built)."""
        if not self.parent.poll(timeout) or self.parent.recv() != "ready":
            raise RuntimeError(f"a fuzzing worker did not start (exit code {self.proc.exitcode})")

    def give(self, task: tuple) -> None:
        self.task = task
        self.started = time.monotonic()
        self.parent.send(task)

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.proc.kill()
        else:
            with suppress(BrokenPipeError, OSError):
                self.parent.send(None)
        self.proc.join(5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()


class _Stop(Exception):
    """SIGTERM: stop, and summarize the cases run so far."""


def _stop(signum, frame):
    raise _Stop


def campaign(opts: argparse.Namespace) -> tuple[list[dict], bool]:
    """Run every case; ``(results in case order, whether all ran)``. With ``--log``, each
    result is appended to the log as it comes, and the cases already in it are not run
    again."""
    results: list[dict] = []
    done: set[tuple[str, int]] = set()
    log = Path(opts.log) if opts.log else None
    if log is not None and log.exists():
        for line in log.read_text().splitlines():
            try:
                r = json.loads(line)
            except ValueError:  # a line cut by a stop
                continue
            if (r["kind"], r["index"]) not in done:
                done.add((r["kind"], r["index"]))
                results.append(r)
    tasks = []
    for i in range(max(opts.problem_files, opts.path_files)):
        if i < opts.problem_files and ("problem", i) not in done:
            tasks.append(("problem", i))
        if i < opts.path_files and ("path", i) not in done:
            tasks.append(("path", i))
    tasks.reverse()  # popped from the end
    total = len(tasks) + len(results)
    if results:
        print(f"fuzz: {len(results)} cases read from {log}, {len(tasks)} to run", file=sys.stderr)
    ctx = mp.get_context("spawn")
    signal.signal(signal.SIGTERM, _stop)
    slots = [_Slot(ctx, opts) for _ in range(max(1, opts.jobs))]
    for s in slots:
        s.ready()
    bases = None
    t0 = time.monotonic()
    last_report = t0
    ran = opts.resumed = len(results)
    complete = False
    logf = log.open("a") if log is not None else None
    try:
        for s in slots:
            if tasks:
                s.give(tasks.pop())
        while any(s.task is not None for s in slots):
            busy = [s for s in slots if s.task is not None]
            now = time.monotonic()
            limit = min(s.started + opts.timeout - now for s in busy)
            ready = wait([s.parent for s in busy], timeout=max(0.05, limit))
            for s in busy:
                late = time.monotonic() - s.started > opts.timeout
                if s.parent not in ready and not late:
                    continue
                task = s.task
                assert task is not None
                res = None
                if s.parent in ready:
                    try:
                        res = s.parent.recv()
                    except (EOFError, OSError):
                        res = None
                if res is None:  # timed out, or the worker died
                    died = not late
                    s.stop(kill=True)
                    code = s.proc.exitcode
                    if bases is None:
                        bases = load_bases()
                    try:
                        m = make_mutant(task[0], task[1], opts.seed, *bases)
                        base, what = m.base, m.describe()
                    except Exception as exc:
                        base, what = "", f"(the engine failed: {exc!r})"
                    category = "died" if died else "timeout"
                    res = {"kind": task[0], "index": task[1], "base": base, "api": category, "cli": {},
                           "seconds": time.monotonic() - s.started,
                           "findings": [{"category": category, "stage": "worker",
                                         "exc_type": f"exit {code}" if died else "",
                                         "site": "", "foliation_site": "",
                                         "message": f"worker exit code {code}" if died else
                                         f"no answer in {opts.timeout:g} s",
                                         "case": f"{task[0]}:{task[1]} {what}"}]}
                    slots[slots.index(s)] = s = _Slot(ctx, opts)
                    s.ready()
                results.append(res)
                if logf is not None:
                    logf.write(json.dumps(res) + "\n")
                    logf.flush()
                s.task = None
                if tasks:
                    s.give(tasks.pop())
            if time.monotonic() - last_report > 30:
                last_report = time.monotonic()
                n = len(results)
                rate = (n - ran) / (last_report - t0)
                bad = sum(1 for r in results for f in r["findings"] if f["category"] in FAILING)
                print(f"fuzz: {n}/{total} cases, {rate:.1f}/s, {bad} failing findings", file=sys.stderr,
                      flush=True)
        complete = True
    except (_Stop, KeyboardInterrupt):
        print(f"fuzz: stopped after {len(results)} of {total} cases", file=sys.stderr)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        for s in slots:
            s.stop(kill=s.task is not None)
        if logf is not None:
            logf.close()
    results.sort(key=lambda r: (r["kind"], r["index"]))
    return results, complete


# -- the summary ----------------------------------------------------------------------------
def _group(f: dict) -> tuple:
    return Finding(**f).group()


def summarize(results: list[dict], opts: argparse.Namespace, wall: float) -> tuple[str, dict, bool]:
    """``(markdown, payload, failed)``."""
    lines = []
    kinds = Counter(r["kind"] for r in results)
    lines.append(f"# Fuzzing foliation's input files (seed {opts.seed})\n")
    resumed = getattr(opts, "resumed", 0)
    lines.append(f"foliation: `{Path(foliation.__file__).parent}`; {kinds['problem']} problem files, "
                 f"{kinds['path']} path files"
                 + (f" ({resumed} read from the log of an earlier run)" if resumed else "")
                 + f", {opts.jobs} job(s), {wall:.0f} s wall "
                 f"({(len(results) - resumed) / max(wall, 1e-9):.1f} cases/s); commands "
                 f"{'as subprocesses' if opts.subprocess else 'in-process through main()'}"
                 f"{', no commands on problem files' if opts.no_solve else ''}.\n")
    lines.append("## Outcomes\n")
    lines.append("| files | stage | outcome | count |\n|---|---|---|---|")
    outcomes = Counter()
    for r in results:
        outcomes[(r["kind"], "api", r["api"])] += 1
        for cmd, o in r["cli"].items():
            outcomes[(r["kind"], f"foliation {cmd}", o)] += 1
    for (kind, stage, o), n in sorted(outcomes.items()):
        lines.append(f"| {kind} | {stage} | {o} | {n} |")
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in results:
        for f in r["findings"]:
            groups[_group(f)].append(f)
    by_cat: dict[str, list[tuple]] = defaultdict(list)
    for g in groups:
        by_cat[g[0]].append(g)
    payload_groups = []
    for cat in (*FAILING, *MESSAGES):
        gs = sorted(by_cat.get(cat, []), key=lambda g: -len(groups[g]))
        cases = {f["case"] for g in gs for f in groups[g]}
        n = sum(len(groups[g]) for g in gs)
        lines.append(f"\n## {cat}: {CATEGORIES.get(cat, 'the worker died')} "
                     f"({n} findings in {len(cases)} cases, {len(gs)} groups)\n")
        for g in gs:
            fs = groups[g]
            f = fs[0]
            stages = ", ".join(sorted({x["stage"] for x in fs}))
            head = (f"`{f['site']}`" + (f" (foliation: `{f['foliation_site']}`)" if f["foliation_site"]
                                        and f["foliation_site"] != f["site"] else "")
                    if cat in ("traceback", "stderr-traceback") else
                    (f"raised at `{f['foliation_site']}`" if f["foliation_site"] else ""))
            lines.append(f"- **{len(fs)}x** {f['exc_type']} {head} [{stages}]: {f['message']}")
            examples = list(dict.fromkeys(x["case"] for x in fs))
            for x in examples[:opts.examples]:
                lines.append(f"  - e.g. {x[:300]}")
            payload_groups.append({"category": cat, "count": len(fs), "exc_type": f["exc_type"],
                                   "site": f["site"], "foliation_site": f["foliation_site"],
                                   "stages": stages, "message": f["message"],
                                   "examples": list(dict.fromkeys(x["case"] for x in fs))[:5]})
    engine = [r for r in results if r["api"] == "engine-error"]
    if engine:
        lines.append(f"\n## engine errors: {len(engine)} cases not run (a bug of tests/fuzz)\n")
        for r in engine[:opts.examples]:
            lines.append(f"- {r['kind']}:{r['index']}: {r['engine_error'].strip().splitlines()[-1]}")
    failed_cats = [c for c in FAILING if by_cat.get(c)]
    if opts.strict:
        failed_cats += [c for c in MESSAGES if by_cat.get(c)]
    lines.append("")
    lines.append("FAILED: " + ", ".join(failed_cats) if failed_cats
                 else "OK: no traceback, bad exit or timeout")
    secs = sorted(r["seconds"] for r in results)
    payload = {"seed": opts.seed, "problem_files": kinds["problem"], "path_files": kinds["path"],
               "jobs": opts.jobs, "wall_s": wall, "subprocess": opts.subprocess, "no_solve": opts.no_solve,
               "case_seconds_median": secs[len(secs) // 2] if secs else None,
               "case_seconds_max": secs[-1] if secs else None,
               "outcomes": [{"files": k, "stage": s, "outcome": o, "count": n}
                            for (k, s, o), n in sorted(outcomes.items())],
               "groups": payload_groups, "command": " ".join(sys.argv)}
    return "\n".join(lines), payload, bool(failed_cats)


def replay(opts: argparse.Namespace) -> int:
    kind, _, index = opts.replay.partition(":")
    if kind not in ("problem", "path") or not index.isdigit():
        print(f"--replay: expected problem:N or path:N, got {opts.replay!r}", file=sys.stderr)
        return 2
    m = make_mutant(kind, int(index), opts.seed, *load_bases())
    out = Path(opts.replay_to
               or Path(tempfile.mkdtemp(prefix="foliation-fuzz-")) / f"mutant-{kind}{m.suffix}")
    out.write_bytes(m.text)
    print(f"{out}: {m.describe()}")
    opts.problem_files = opts.path_files = 0
    w = _Worker(opts)
    w.folder = out.parent
    res = w.run(kind, int(index))
    print(json.dumps(res, indent=1))
    return 1 if any(f["category"] in FAILING for f in res["findings"]) else 0


def main(argv=None) -> int:
    opts = _args(argv)
    if opts.replay:
        return replay(opts)
    t0 = time.monotonic()
    results, complete = campaign(opts)
    wall = time.monotonic() - t0
    table, payload, failed = summarize(results, opts, wall)
    if not complete:
        table += "\n\nINCOMPLETE: the campaign was stopped before its last case"
        payload["complete"] = False
    print(table)
    if opts.out:
        from common import machine, write

        payload["machine"] = machine()
        print(f"-> {write(opts.out, payload, table)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
