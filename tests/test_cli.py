"""The command line: exit codes, path files, check."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from foliation.cli.main import main
from foliation.problems import resolve_problem


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "path.json"
    rc = main(["solve", "ur5-obstacles", "--seed", "1", "--time-limit", "60", "-o", str(out), "-q"])
    assert rc == 0
    return out


def test_solve_writes_documented_path_file(solved):
    doc = json.loads(solved.read_text())
    assert doc["schema"] == 1 and doc["solved"] is True and doc["problem"] == "ur5-obstacles"
    assert [j["name"] for j in doc["layout"]][0] == "ur5/shoulder_pan_joint"
    assert {j["type"] for j in doc["layout"]} == {"revolute"}
    s = doc["samples"]
    assert s["step"] == 0.01 and s["t"][0] == 0.0 and s["t"][-1] == pytest.approx(doc["length"])
    assert len(s["t"]) == len(s["q"]) and len(doc["segments"]) == len(doc["waypoints"]) - 1
    for key in ("wall_time_s", "cpu_time_s", "iterations", "nodes", "collision_checks"):
        assert key in doc["stats"]
    assert doc["stats"]["length"] <= doc["stats"]["length_before_optimization"] + 1e-12


def test_check_accepts_solution(solved, capsys):
    assert main(["check", "ur5-obstacles", str(solved)]) == 0
    assert "valid" in capsys.readouterr().out


def test_check_rejects_jump(solved, tmp_path, capsys):
    doc = json.loads(solved.read_text())
    k = len(doc["samples"]["q"]) // 2
    doc["samples"]["q"][k][0] += 0.3
    bad = tmp_path / "jump.json"
    bad.write_text(json.dumps(doc))
    assert main(["check", "ur5-obstacles", str(bad)]) == 1
    assert "discontinuity" in capsys.readouterr().out


def test_check_rejects_collision(solved, tmp_path, capsys):
    doc = json.loads(solved.read_text())
    # move an intermediate waypoint into the wall, and rebuild consistent samples
    from foliation.paths import PathVector, StraightPath
    from foliation.problems import load_problem
    from foliation.problems.pathfile import path_document

    pb = load_problem(resolve_problem("ur5-obstacles")).build()
    wps = [np.array(w) for w in doc["waypoints"]]
    wps.insert(1, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    path = PathVector(pb.space, [StraightPath(pb.space, a, b) for a, b in zip(wps[:-1], wps[1:])])
    bad_doc = path_document(pb.space, "ur5-obstacles", None, path, pb.q_init, pb.q_goals)
    bad = tmp_path / "collision.json"
    bad.write_text(json.dumps(bad_doc))
    assert main(["check", "ur5-obstacles", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "segment 0" in out and ("collision" in out or "clearance" in out)


def test_examples_lists_every_bundled_example_simplest_first_with_a_summary(capsys):
    from foliation.cli.examples import EXAMPLE_ORDER
    from foliation.problems import bundled_examples

    assert main(["examples"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split("\t")[0] for line in lines]
    assert sorted(names) == sorted(bundled_examples())
    assert names[:2] == ["ur5-obstacles", "ur5-tray"]  # motion planning first
    assert names == [n for n in EXAMPLE_ORDER if n in names] + sorted(set(names) - set(EXAMPLE_ORDER))
    for line in lines:
        name, summary = line.split("\t")
        assert 20 < len(summary) <= 100, name  # one line, short


def test_version_prints_the_package_version(capsys):
    import foliation

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"foliation {foliation.__version__}\n"


def test_version_is_read_from_one_place():
    from pathlib import Path

    tomllib = pytest.importorskip("tomllib")  # Python 3.11
    project = tomllib.loads((Path(__file__).parent.parent / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "foliation.__version__"}


@pytest.mark.parametrize("argv", [
    ["-q", "solve", "ur5-obstacles"], ["solve", "ur5-obstacles", "-q"],
    ["solve", "--quiet", "ur5-obstacles"],
])
def test_quiet_before_or_after_the_subcommand_keeps_warnings_only(tmp_path, caplog, argv):
    import logging

    with caplog.at_level(logging.DEBUG):
        assert main([*argv, "--seed", "1", "--no-shortcut", "-o", str(tmp_path / "p.json")]) == 0
    foliation_records = [r for r in caplog.records if r.name.startswith("foliation")]
    assert all(r.levelno >= logging.WARNING for r in foliation_records)
    assert json.loads((tmp_path / "p.json").read_text())["solved"] is True


@pytest.mark.parametrize("argv", [["-v", "solve", "ur5-obstacles"], ["solve", "ur5-obstacles", "-v"]])
def test_verbose_before_or_after_the_subcommand_logs_debug(tmp_path, caplog, argv):
    import logging

    with caplog.at_level(logging.INFO):  # the root at INFO: -v lowers foliation's level for the call
        caplog.handler.setLevel(logging.DEBUG)
        assert main([*argv, "--seed", "1", "--no-shortcut", "-o", str(tmp_path / "p.json")]) == 0
    assert any(r.levelno == logging.DEBUG and r.name.startswith("foliation") for r in caplog.records)
    assert logging.getLogger("foliation").level == logging.NOTSET  # given back after the call


@pytest.mark.parametrize("argv", [
    ["campaign", "run", "c.yaml", "-o", "db", "-q"], ["-q", "campaign", "run", "c.yaml", "-o", "db"],
    ["campaign", "report", "db", "-o", "out", "-v"], ["examples", "-q"], ["schema", "-v"],
])
def test_log_options_are_accepted_after_every_subcommand(argv):
    from foliation.cli.main import _parser

    args = _parser(argv).parse_args(argv)
    assert args.quiet is ("-q" in argv) and args.verbose is ("-v" in argv)


@pytest.mark.parametrize("argv,message", [
    (["-v", "examples", "-q"], "-v/--verbose and -q/--quiet: give one"),
    (["-q", "-v", "examples"], "-v/--verbose and -q/--quiet: give one"),
    (["bogus"], "invalid choice: 'bogus'"),
    (["solve", "ur5-obstacles", "--seed", "-1"], "--seed:"),
    (["examples", "--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_command_lines_exit_2_with_a_message(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_solve_progress_is_a_tqdm_bar_on_a_terminal_only(monkeypatch):
    import io
    import sys

    from foliation.cli.common import progress_printer
    from foliation.planners.result import Progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    assert progress_printer(False, 10.0) is None  # pytest's stderr is no terminal
    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    assert progress_printer(True, 10.0) is None  # -q
    bar = progress_printer(False, 10.0)
    assert bar is not None
    bar(Progress(iterations=50, nodes=12, components=2, elapsed_s=2.5))
    bar(Progress(iterations=100, nodes=30, components=1, elapsed_s=5.0))
    bar.close()
    out = err.getvalue()
    assert "5.0/10 s, 100 it, 30 nodes, 1 cc" in out and "50%" in out


def _problem_copy(tmp_path, edit):
    src = resolve_problem("ur5-obstacles")
    d = yaml.safe_load(src.read_text())
    for m in d["models"]:
        if not m["urdf"].startswith("package://"):
            m["urdf"] = str(src.parent / m["urdf"])
    edit(d)
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d))
    return str(p)


@pytest.mark.parametrize("edit,message", [
    (lambda d: d.update(bogus=1), "unknown key 'bogus'"),
    (lambda d: d.update(initial=[0, 0]), "6 coordinates"),
    (lambda d: d.update(initial=[0.0] * 6), "initial configuration is invalid"),
    (lambda d: d.update(goals=[[0.0] * 6]), "goal configuration 0 is invalid"),
])
def test_bad_input_exits_2(tmp_path, capsys, edit, message):
    rc = main(["solve", _problem_copy(tmp_path, edit), "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and "Traceback" not in err


def test_missing_files_exit_2(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "none.yaml")]) == 2
    assert main(["check", "ur5-obstacles", str(tmp_path / "none.json")]) == 2
    assert main(["solve"]) == 2
    assert "not found" in capsys.readouterr().err


def test_unsolved_exits_1(tmp_path):
    out = tmp_path / "p.json"
    p = _problem_copy(tmp_path, lambda d: d["planner"].update(max_iterations=1))
    assert main(["solve", p, "-o", str(out), "-q"]) == 1
    assert json.loads(out.read_text())["solved"] is False


def test_step_by_step_example_runs():
    import runpy
    from pathlib import Path

    ex = Path(__file__).parent.parent / "examples" / "01_step_by_step_birrt.py"
    mod = runpy.run_path(str(ex))
    assert mod["main"](["--seed", "0"]) == 0


def test_unwritable_output_exits_2(tmp_path, capsys):
    folder = tmp_path / "afolder"
    folder.mkdir()
    assert main(["solve", "ur5-obstacles", "-o", str(folder), "-q"]) == 2
    assert "is a folder" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["graph", "grasp-ball", "-o", str(blocker / "g.svg")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error" in err


def test_written_files_are_complete_and_get_the_usual_mode(tmp_path, monkeypatch):
    import os
    import stat

    from foliation.fileio import write_text_atomic

    old = os.umask(0o022)
    try:
        target = tmp_path / "sub" / "f.json"
        write_text_atomic(target, "{}\n")
        assert target.read_text() == "{}\n"
        assert stat.S_IMODE(target.stat().st_mode) == 0o644
        assert [p.name for p in target.parent.iterdir()] == ["f.json"]  # no temporary left

        def fail(*_):
            raise OSError("disk full")
        monkeypatch.setattr(os, "fsync", fail)
        with pytest.raises(OSError, match="disk full"):
            write_text_atomic(target, "new")
        assert target.read_text() == "{}\n"  # the old file stays whole
        assert [p.name for p in target.parent.iterdir()] == ["f.json"]
    finally:
        os.umask(old)


@pytest.mark.parametrize("enabled", [True, False])
def test_solve_in_process_leaves_the_garbage_collector_as_it_was(tmp_path, enabled):
    """``solve`` turns the cyclic collector off while it loads and builds the problem; a
    call of ``main`` gives it back as it found it (on or off, nothing frozen), solved or
    refused."""
    import gc

    was = gc.isenabled()
    try:
        (gc.enable if enabled else gc.disable)()
        assert main(["solve", "ur5-obstacles", "--seed", "1", "-q", "--no-shortcut",
                     "-o", str(tmp_path / "p.path")]) == 0
        assert gc.isenabled() is enabled and gc.get_freeze_count() == 0
        assert main(["solve", str(tmp_path / "missing.yaml"), "-q"]) == 2
        assert gc.isenabled() is enabled and gc.get_freeze_count() == 0
    finally:
        (gc.enable if was else gc.disable)()
