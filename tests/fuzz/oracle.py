"""Running mutated files through foliation, and what breaks the contract.

The contract of input files (README, "Problem files", "Path files"; ``foliation.errors``):

* the library raises nothing but :class:`~foliation.errors.FoliationError` on a bad file;
* a :class:`~foliation.errors.ProblemFileError` or :class:`~foliation.errors.PathFileError`
  names the file, each line of it;
* a problem-file error carries its key path (``exc.errors[i].key_path``) where the document
  is a mapping and the error is about something in it;
* the command exits 0, 1 or 2, with a one-line message naming the file and never a
  traceback.

Each breach is a :class:`Finding`. The judges return ``(outcome, findings)``.
"""

from __future__ import annotations

import contextlib
import io
import logging
import re
import subprocess
import sys
import traceback
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import foliation
from foliation.errors import FoliationError, PathFileError, ProblemFileError

from .mutate import PATH_FIXTURES, Mutant

__all__ = [
    "CliRun",
    "Finding",
    "judge_cli",
    "judge_path",
    "judge_problem",
    "judge_run",
    "make_path_fixtures",
    "model_cache",
    "path_commands",
    "problem_commands",
    "run_cli",
    "run_cli_subprocess",
]

PACKAGE = Path(foliation.__file__).resolve().parent
TRACEBACK = "Traceback (most recent call last)"

CATEGORIES = {
    "traceback": "an exception other than FoliationError escaped",
    "stderr-traceback": "a traceback on stderr",
    "bad-exit": "an exit code outside {0, 1, 2}",
    "no-file": "an error message that does not name its file",
    "no-key-path": "a problem-file error without a key path (the document is a mapping)",
    "other-error": "a FoliationError that is not a ProblemFileError/PathFileError",
    "no-message": "exit 2 without an error message",
    "timeout": "no answer within the time limit of a case",
    "died": "the worker process died (a signal, or an exit from C code)",
}


@dataclass
class Finding:
    """One breach of the contract."""

    category: str
    """A key of :data:`CATEGORIES`."""
    stage: str
    """Where: ``load``, ``build``, ``read+check``, or the command (``cli check``)."""
    exc_type: str = ""
    site: str = ""
    """Deepest frame of the traceback, ``file:line``."""
    foliation_site: str = ""
    """Deepest frame in foliation's own code, ``file:line``."""
    message: str = ""
    """First line of the message, shortened."""
    case: str = ""
    """The mutation (:meth:`Mutant.describe`)."""

    def group(self) -> tuple[str, ...]:
        """What findings of the same cause share."""
        if self.category in ("traceback", "stderr-traceback"):
            return (self.category, self.exc_type, self.site, self.foliation_site)
        return (self.category, self.exc_type, self.foliation_site, template(self.message))

    def as_dict(self) -> dict[str, str]:
        return asdict(self)


# -- tracebacks and messages ----------------------------------------------------------------
def _short(filename: str) -> str:
    p = filename.replace("\\", "/")
    pkg = str(PACKAGE).replace("\\", "/")
    if p.startswith(pkg + "/"):
        return "src/foliation/" + p[len(pkg) + 1:]
    for marker in ("/site-packages/", "/dist-packages/"):
        if marker in p:
            return p.split(marker, 1)[1]
    m = re.search(r"/lib/python3\.\d+/(.*)$", p)
    return f"stdlib/{m.group(1)}" if m else p


def sites(exc: BaseException) -> tuple[str, str]:
    """``(deepest frame, deepest frame in foliation)`` of an exception, as ``file:line``."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return "", ""
    last = frames[-1]
    ours = [f for f in frames if Path(f.filename).resolve().is_relative_to(PACKAGE)]
    fol = f"{_short(ours[-1].filename)}:{ours[-1].lineno}" if ours else ""
    if isinstance(exc, RecursionError):  # where the stack ran out is chance: name the module
        return f"{_short(last.filename).rsplit('/', 1)[0]}/ (recursion)", fol
    return f"{_short(last.filename)}:{last.lineno}", fol


def _first_line(text: str, limit: int = 240) -> str:
    line = next((x for x in text.splitlines() if x.strip()), "")
    return line if len(line) <= limit else line[:limit - 3] + "..."


def template(message: str) -> str:
    """A message with its particulars (files, numbers, quoted names) blanked, to group by."""
    t = re.sub(r"(/[^\s:'\"]+)+", "<file>", message)
    t = re.sub(r"'[^']*'|\"[^\"]*\"", "<s>", t)
    t = re.sub(r"\d+(\.\d+)?(e[-+]?\d+)?", "N", t)
    return t[:160]


def crash(exc: BaseException, stage: str, case: str) -> Finding:
    site, fol = sites(exc)
    return Finding("traceback", stage, type(exc).__name__, site, fol,
                   _first_line(f"{type(exc).__name__}: {exc}"), case)


def _raised(exc: BaseException) -> str:
    return sites(exc)[1]


# -- problem files --------------------------------------------------------------------------
_TOP_LEVEL = re.compile(
    r"missing required key|unknown key|either `graph` or `factory`|invalid YAML|not a text|not found|"
    r"cannot read|^expected a mapping")


def is_mapping_document(path: Path) -> bool:
    """Whether the file parses (as foliation reads it) to a mapping."""
    from foliation.fileio import load_yaml

    try:
        return isinstance(load_yaml(path.read_text(encoding="utf-8"), path, ValueError), dict)
    except Exception:
        return False


def problem_error_findings(exc: FoliationError, path: Path, stage: str, case: str,
                           mapping: bool | None = None) -> list[Finding]:
    """What an error raised by reading or building the problem file ``path`` lacks."""
    out = []
    text = str(exc)
    where = _raised(exc)
    name = path.name
    if not isinstance(exc, ProblemFileError):
        out.append(Finding("other-error", stage, type(exc).__name__, "", where, _first_line(text), case))
    bad = [line for line in text.splitlines() if line.strip() and name not in line]
    if bad:
        out.append(Finding("no-file", stage, type(exc).__name__, "", where, _first_line(bad[0]), case))
    if isinstance(exc, ProblemFileError):
        if mapping is None:
            mapping = is_mapping_document(path)
        for e in exc.errors:
            if mapping and not e.key_path and not _TOP_LEVEL.search(e.message):
                out.append(Finding("no-key-path", stage, type(exc).__name__, "", where,
                                   _first_line(e.line()), case))
                break
    return out


def judge_problem(path: Path, case: str = "", build: bool = True) -> tuple[str, list[Finding]]:
    """``load_problem(path)`` and, if it loads, ``.build()``.

    Outcomes: ``load-error``, ``build-error``, ``built`` (``loaded`` without ``build``),
    ``crash``."""
    from foliation.problems import load_problem

    try:
        spec = load_problem(path)
    except FoliationError as exc:
        return "load-error", problem_error_findings(exc, path, "load", case)
    except Exception as exc:
        return "crash", [crash(exc, "load", case)]
    if not build:
        return "loaded", []
    try:
        spec.build()
    except FoliationError as exc:
        return "build-error", problem_error_findings(exc, path, "build", case, mapping=True)
    except Exception as exc:
        return "crash", [crash(exc, "build", case)]
    return "built", []


# -- path files -----------------------------------------------------------------------------
def judge_path(problem: Any, path: Path, case: str = "") -> tuple[str, list[Finding]]:
    """``check_path(problem, read_path_file(path), str(path))``, as ``foliation check``
    does. Outcomes: ``valid``, ``invalid``, ``error``, ``crash``."""
    from foliation.problems import check_path, read_path_file

    try:
        doc = read_path_file(path)
        res = check_path(problem, doc, str(path))
    except FoliationError as exc:
        out = []
        where = _raised(exc)
        if not isinstance(exc, PathFileError):
            out.append(Finding("other-error", "read+check", type(exc).__name__, "", where,
                               _first_line(str(exc)), case))
        if path.name not in str(exc):
            out.append(Finding("no-file", "read+check", type(exc).__name__, "", where,
                               _first_line(str(exc)), case))
        return "error", out
    except Exception as exc:
        return "crash", [crash(exc, "read+check", case)]
    return ("valid" if res.valid else "invalid"), []


# -- the command line -----------------------------------------------------------------------
@dataclass
class CliRun:
    code: int | None
    stdout: str
    stderr: str
    exc: BaseException | None = None
    timed_out: bool = False


def run_cli(argv: Sequence[str]) -> CliRun:
    """``foliation.cli.main.main(argv)`` in this process, its output captured; an exception
    escaping ``main`` is kept (a process would print its traceback and exit 1)."""
    from foliation.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    root = logging.getLogger()
    handlers = root.handlers[:]
    root.handlers.clear()  # main's logging.basicConfig then writes to the captured stderr
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(argv))
            except Exception as exc:
                return CliRun(None, out.getvalue(), err.getvalue(), exc)
    finally:
        root.handlers[:] = handlers
    return CliRun(code, out.getvalue(), err.getvalue())


def run_cli_subprocess(argv: Sequence[str], timeout: float, env: dict | None = None) -> CliRun:
    """``python -m foliation ARGV`` in a new process."""
    try:
        p = subprocess.run([sys.executable, "-m", "foliation", *argv], capture_output=True, text=True,
                           timeout=timeout, env=env, errors="replace", stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:
        return CliRun(None, _text(exc.stdout), _text(exc.stderr), timed_out=True)
    return CliRun(p.returncode, p.stdout, p.stderr)


def _text(x: Any) -> str:
    return x.decode(errors="replace") if isinstance(x, bytes) else (x or "")


def _stderr_traceback(stderr: str) -> tuple[str, str, str, str]:
    """``(type, site, foliation site, last line)`` of the last traceback printed in ``stderr``."""
    tb = stderr[stderr.rindex(TRACEBACK):]
    files = re.findall(r'File "([^"]+)", line (\d+)', tb)
    site = f"{_short(files[-1][0])}:{files[-1][1]}" if files else ""
    ours = [(f, n) for f, n in files if Path(f).resolve().is_relative_to(PACKAGE)]
    fol = f"{_short(ours[-1][0])}:{ours[-1][1]}" if ours else ""
    lines = [x for x in tb.splitlines() if x and not x.startswith(" ")]
    last = lines[-1] if lines else ""
    exc_type = last.split(":", 1)[0] if re.match(r"^[\w.]+(:|$)", last) else ""
    return exc_type, site, fol, last


def judge_cli(argv: Sequence[str], files: Sequence[Path], case: str = "",
              run: Any = run_cli) -> tuple[str, list[Finding]]:
    """Run a command and judge it (:func:`judge_run`)."""
    return judge_run(argv, run(argv), files, case)


def judge_run(argv: Sequence[str], r: CliRun, files: Sequence[Path], case: str = ""
              ) -> tuple[str, list[Finding]]:
    """Judge a run of a command; ``files``: the input files, one of which an error message
    must name. The outcome is the exit code (``exit 0``), ``crash`` or ``timeout``."""
    stage = f"cli {argv[0]}"
    if r.timed_out:
        return "timeout", [Finding("timeout", stage, case=case)]
    if r.exc is not None:
        return "crash", [crash(r.exc, stage, case)]
    out = []
    if TRACEBACK in r.stderr:
        exc_type, site, fol, last = _stderr_traceback(r.stderr)
        out.append(Finding("stderr-traceback", stage, exc_type, site, fol, _first_line(last), case))
    if r.code not in (0, 1, 2):
        out.append(Finding("bad-exit", stage, str(r.code), "", "", _first_line(r.stderr[-2000:]), case))
    if r.code == 2 and not out:
        lines = r.stderr.splitlines()
        start = next((i for i, x in enumerate(lines) if x.startswith("foliation: error:")), None)
        if start is None:
            out.append(Finding("no-message", stage, "", "", "", _first_line(r.stderr), case))
        else:
            msg = lines[start][len("foliation: error:"):].strip()
            if not any(f.name in msg for f in files):
                out.append(Finding("no-file", stage, "", "", "", _first_line(msg), case))
    if out and any(f.category in ("stderr-traceback", "bad-exit") for f in out):
        return "crash", out
    return f"exit {r.code}", out


def problem_commands(m: Mutant, problem: Path, folder: Path, solve: bool) -> list[list[str]]:
    """Commands run on a mutated problem file: ``check`` against the base's path file,
    ``graph`` for a manipulation problem, and ``solve --time-limit 0.5`` if ``solve``."""
    cmds = []
    if m.base in PATH_FIXTURES:
        cmds.append(["check", str(problem), str(PATH_FIXTURES[m.base])])
    if m.base.startswith("grasp-ball") or m.base == "ur3-spheres":
        cmds.append(["graph", str(problem), "-o", str(folder / "graph.dot"), "--no-dot"])
    if solve:
        cmds.append(["solve", str(problem), "--time-limit", "0.5", "-q", "-o", str(folder / "out.path.json")])
    return cmds


def path_commands(m: Mutant, path: Path, folder: Path) -> list[list[str]]:
    """Commands run on a mutated path file: ``check`` with its problem, and ``graph
    --stats`` for a manipulation problem."""
    cmds = [["check", m.base, str(path)]]
    if m.base == "grasp-ball":
        cmds.append(["graph", m.base, "-o", str(folder / "graph.dot"), "--no-dot", "--stats", str(path)])
    return cmds


# -- speed and fixtures ---------------------------------------------------------------------
@contextlib.contextmanager
def model_cache() -> Iterator[None]:
    """Models loaded once per (name, files, root joint, folder): building a problem then
    costs milliseconds instead of the ~0.4 s of reading meshes. Only successful loads are
    kept; the merged models are built anew each time, as without the cache."""
    import foliation.model.composite as composite

    original = getattr(composite, "_load_one", None)
    if original is None:  # the loader was renamed: run without the cache
        yield
        return
    cache: dict[tuple, Any] = {}

    def cached(spec, extra_dirs):
        key = (spec.name, str(spec.urdf), str(spec.srdf), spec.root_joint, str(spec.base),
               tuple(str(d) for d in extra_dirs))
        hit = cache.get(key)
        if hit is None:
            hit = cache[key] = original(spec, extra_dirs)
        return hit

    composite._load_one = cached
    try:
        yield
    finally:
        composite._load_one = original


def make_path_fixtures(folder: Path | None = None) -> None:
    """Write the path files of :data:`~fuzz.mutate.PATH_FIXTURES` again (``foliation solve
    NAME --seed 1 --sample-step 0.2``), their ``problem_file`` made relative."""
    import json

    from foliation.cli.main import main
    from foliation.problems import write_path_file

    for name, target in PATH_FIXTURES.items():
        out = (folder or target.parent) / target.name
        code = main(["solve", name, "--seed", "1", "-q", "--sample-step", "0.2", "-o", str(out)])
        if code != 0:
            raise RuntimeError(f"foliation solve {name} --seed 1 did not solve (exit {code})")
        doc = json.loads(out.read_text())
        doc["problem_file"] = f"src/foliation/problems/data/{name}.yaml"
        write_path_file(doc, out)
