"""The package as a user gets it: a wheel built from the sources, installed in a fresh
virtual environment, runs the command with its bundled problems and scenes."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import foliation
from foliation.cli.main import main

ROOT = Path(__file__).resolve().parent.parent


def _run(cmd, cwd, **kw) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the venv's package only
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=120, **kw)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built (``python -m build --wheel``) from a copy of the sources, so that the
    build leaves nothing in the work tree."""
    pytest.importorskip("build")
    tmp = tmp_path_factory.mktemp("packaging")
    src = tmp / "src-copy"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "src", src / "src",
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    r = _run([sys.executable, "-m", "build", "--wheel", "--outdir", str(tmp / "dist"), str(src)], tmp)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    (whl,) = (tmp / "dist").glob("foliation-*.whl")
    return whl


@pytest.fixture(scope="module")
def venv(wheel) -> Path:
    """A fresh virtual environment with the wheel installed and no other download: the
    dependencies come from this interpreter's site-packages."""
    env = wheel.parent.parent / "venv"
    r = _run([sys.executable, "-m", "venv", "--system-site-packages", str(env)], wheel.parent)
    assert r.returncode == 0, r.stderr
    r = _run([str(env / "bin" / "python"), "-m", "pip", "install", "--no-deps", "--no-index",
              "--quiet", str(wheel)], wheel.parent)
    assert r.returncode == 0, r.stderr
    return env


def test_the_wheel_is_named_after_the_version_and_passes_twine_check(wheel):
    assert wheel.name == f"foliation-{foliation.__version__}-py3-none-any.whl"
    pytest.importorskip("twine")
    r = _run([sys.executable, "-m", "twine", "check", "--strict", str(wheel)], wheel.parent)
    assert r.returncode == 0 and "PASSED" in r.stdout, r.stdout + r.stderr


def test_the_installed_command_prints_its_version(venv):
    r = _run([str(venv / "bin" / "foliation"), "--version"], venv)
    assert (r.returncode, r.stdout, r.stderr) == (0, f"foliation {foliation.__version__}\n", "")
    code = "import importlib.metadata as m, foliation; print(m.version('foliation'), foliation.__file__)"
    r = _run([str(venv / "bin" / "python"), "-c", code], venv)
    version, file = r.stdout.split()
    assert version == foliation.__version__ and Path(file).is_relative_to(venv)


def test_the_installed_command_lists_and_solves_the_bundled_examples(venv, capsys):
    r = _run([str(venv / "bin" / "foliation"), "examples"], venv)
    assert r.returncode == 0, r.stderr
    assert main(["examples"]) == 0
    assert r.stdout == capsys.readouterr().out  # every example of the sources, in their order
    assert r.stdout.startswith("ur5-obstacles\t")
    # the problem files and the scenes they load come with the wheel
    out = venv / "p.json"
    r = _run([str(venv / "bin" / "foliation"), "solve", "ur5-obstacles", "--seed", "1", "--no-shortcut",
              "-q", "-o", str(out)], venv)
    assert r.returncode == 0 and out.is_file(), r.stderr
