"""Hostile input files: foliation refuses them cleanly (the engine is in tests/fuzz/).

Mutated problem files (YAML) and path files (JSON), made from the bundled examples and
from the path files of ``ur5-obstacles`` and ``grasp-ball`` under ``tests/data/fuzz/``:

* ``load_problem`` and ``.build()``, ``read_path_file`` and ``check_path`` raise nothing but
  :class:`~foliation.errors.FoliationError`; every error names its file, each line of it;
  a problem-file error carries its key path where the document is a mapping;
* ``foliation check`` and ``foliation graph`` (through ``main``) exit 0, 1 or 2, print no
  traceback, and an exit 2 names the file.

Named cases (one per kind of hostility) first, then a bounded, seeded hypothesis run. The
longer campaign is ``benchmarks/fuzz_inputs.py``. Models are loaded once
(:func:`fuzz.oracle.model_cache`), so that building a problem costs milliseconds.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from fuzz.mutate import PATH_FIXTURES, Mutant, fixed_path_mutants, fixed_problem_mutants
from fuzz.oracle import (
    judge_run,
    model_cache,
    path_commands,
    problem_commands,
    problem_error_findings,
    run_cli,
)
from fuzz.strategies import bases, path_files, problem_files
from hypothesis import HealthCheck, Phase, given, settings

from foliation.errors import FoliationError
from foliation.problems import bundled_examples, check_path, load_problem, read_path_file

FIXED_PROBLEMS = fixed_problem_mutants(bases()[0])
FIXED_PATHS = fixed_path_mutants(bases()[1])
SOLVED = ["bounds-deleted", "factory-deleted"]
"""Named problem files also given to ``foliation solve``."""


def fuzz(n: int):
    """Hypothesis settings of a bounded, deterministic run of ``n`` examples. No shrinking
    (it would take minutes per failure): each distinct failure is reported with the first
    example that showed it, whose mutations are listed in its repr."""
    return settings(max_examples=n, derandomize=True, deadline=None, database=None,
                    phases=[Phase.explicit, Phase.generate],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module", autouse=True)
def _models_loaded_once():
    with model_cache():
        yield


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def problems(_models_loaded_once) -> dict:
    """The problems that the path fixtures solve, built."""
    return {name: load_problem(bundled_examples()[name]).build() for name in PATH_FIXTURES}


def _write(folder: Path, m: Mutant) -> Path:
    path = folder / f"mutant-{m.kind}{m.suffix}"
    path.write_bytes(m.text)
    return path


def _inputs(m: Mutant, path: Path) -> list[Path]:
    """The files a message may name: the mutated file, and the path file that ``check`` is
    given with a problem file."""
    return [path, *([PATH_FIXTURES[m.base]] if m.base in PATH_FIXTURES else [])]


def load_and_build(path: Path) -> None:
    """``load_problem(path).build()``: a FoliationError is checked, anything else raised."""
    stage = "load"
    try:
        spec = load_problem(path)
        stage = "build"
        spec.build()
    except FoliationError as exc:
        found = [f for f in problem_error_findings(exc, path, stage, "") if f.category != "other-error"]
        assert not found, "\n".join(f"{f.category} ({f.stage}): {f.message}" for f in found)


def read_and_check(problem, path: Path) -> None:
    """What ``foliation check`` does: a FoliationError must name the file."""
    try:
        check_path(problem, read_path_file(path), str(path))
    except FoliationError as exc:
        assert path.name in str(exc), f"the message does not name {path.name}: {exc}"


def run_commands(commands: list[list[str]], files: list[Path]) -> None:
    """Each command through ``main``: an exception escaping it is raised again; exit 0, 1
    or 2, no traceback on stderr, an exit 2 naming one of ``files``."""
    for argv in commands:
        r = run_cli(argv)
        if r.exc is not None:
            raise r.exc
        _, found = judge_run(argv, r, files)
        assert not found, f"foliation {' '.join(argv[:1])}: " + "; ".join(
            f"{f.category}: {f.message}" for f in found) + f"\nstderr: {r.stderr[-1500:]}"


def test_the_bases_are_valid(problems):
    """Every bundled example builds, and each path fixture is a valid solution."""
    for path in bundled_examples().values():
        load_problem(path).build()
    for name, path in PATH_FIXTURES.items():
        assert check_path(problems[name], read_path_file(path), str(path)).valid
        r = run_cli(["check", name, str(path)])
        assert r.exc is None and r.code == 0, r.stderr


# -- named cases ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(FIXED_PROBLEMS))
def test_named_hostile_problem_file(name, folder):
    m = FIXED_PROBLEMS[name]
    path = _write(folder, m)
    load_and_build(path)
    run_commands(problem_commands(m, path, folder, solve=False), _inputs(m, path))


@pytest.mark.parametrize("name", SOLVED)
def test_named_hostile_problem_file_solved(name, folder):
    """``foliation solve --time-limit 0.5`` on files that load and fail when planning."""
    m = FIXED_PROBLEMS[name]
    path = _write(folder, m)
    run_commands([["solve", str(path), "--time-limit", "0.5", "-q", "-o", str(folder / "out.json")]], [path])


@pytest.mark.parametrize("name", list(FIXED_PATHS))
def test_named_hostile_path_file(name, folder, problems):
    m = FIXED_PATHS[name]
    path = _write(folder, m)
    read_and_check(problems[m.base], path)
    run_commands(path_commands(m, path, folder), [path])


# -- generated cases ------------------------------------------------------------------------
@fuzz(80)
@given(m=problem_files())
def test_mutated_problem_files_load_or_fail_cleanly(m, folder):
    load_and_build(_write(folder, m))


@fuzz(20)
@given(m=path_files())
def test_mutated_path_files_check_or_fail_cleanly(m, folder, problems):
    read_and_check(problems[m.base], _write(folder, m))


@fuzz(15)
@given(m=problem_files(only=(*PATH_FIXTURES, "grasp-ball-factory")))
def test_foliation_check_and_graph_on_mutated_problem_files(m, folder):
    path = _write(folder, m)
    run_commands(problem_commands(m, path, folder, solve=False), _inputs(m, path))


@fuzz(10)
@given(m=path_files())
def test_foliation_check_and_graph_on_mutated_path_files(m, folder):
    path = _write(folder, m)
    run_commands(path_commands(m, path, folder), [path])
