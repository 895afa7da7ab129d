"""The flat top level: ``import foliation as fo`` gives the names a user needs, lazily."""

from __future__ import annotations

import subprocess
import sys

import pytest

import foliation as fo


def test_import_loads_no_heavy_module():
    code = ("import sys, foliation; heavy = [m for m in ('pinocchio', 'coal', 'numpy', 'yaml', 'viser') "
            "if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_listed_name_resolves_to_its_definition():
    import foliation.manipulation.planner as mp
    import foliation.problems.problem as pp

    missing = [n for n in fo.__all__ if not hasattr(fo, n)]
    assert not missing
    assert fo.ManipulationRRT is mp.ManipulationRRT and fo.load_problem is pp.load_problem
    with pytest.raises(AttributeError, match="no attribute 'ManipulationRTT'"):
        fo.ManipulationRTT  # noqa: B018


def test_a_problem_solves_from_the_top_level():
    problem = fo.load_problem(fo.resolve_problem("grasp-ball-factory")).build()
    result = problem.make_planner(None, fo.PlannerOptions(time_limit=30)).solve(fo.rng(1))
    assert result.solved and isinstance(problem, fo.Problem)


def test_the_command_line_starts_without_numpy_pinocchio_or_pydantic():
    code = ("import sys, foliation.cli.main; heavy = [m for m in ('pinocchio', 'coal', 'pydantic', "
            "'viser', 'matplotlib', 'toppra', 'numpy') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_solving_loads_only_what_it_uses(tmp_path):
    """A whole ``foliation solve`` of a manipulation problem imports neither scipy.linalg
    (the solver loads its LAPACK routines alone), the trajectory module, the goal sets and inverse kinematics (no goal section),
    the obstacles (none), the path file schema (it is written, not read), numpy.ma, nor a
    viewer or plotting library."""
    out = tmp_path / "x.path"
    code = ("import sys; from foliation.cli.main import main; "
            f"rc = main(['solve', 'grasp-ball-factory', '--no-shortcut', '-q', '-o', {str(out)!r}]); "
            "heavy = [m for m in ('scipy.linalg', 'toppra', 'viser', 'matplotlib', "
            "'foliation.optimization.trajectory', 'foliation.problems.check', 'foliation.ik', "
            "'foliation.model.obstacles', 'foliation.problems.pathfile_schema', 'numpy.ma') "
            "if m in sys.modules]; "
            "print(rc, heavy)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "0 []"
