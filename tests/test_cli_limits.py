"""The command line's limits: numeric flags in range, outputs sized before they are built,
setup counted against the time limit, outputs that are not regular files refused, SIGINT
and SIGTERM stopping `solve` cleanly."""

from __future__ import annotations

import json
import os
import queue
import signal
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import yaml

from foliation.cli.main import main
from foliation.errors import FoliationError
from foliation.fileio import OutputError, write_text_atomic
from foliation.problems import resolve_problem

SRC = Path(__file__).parent.parent / "src"


def _problem(tmp_path: Path, name: str = "p.yaml", **edits) -> Path:
    """ur5-obstacles, its models' paths made absolute, with top-level keys replaced."""
    src = resolve_problem("ur5-obstacles")
    d = yaml.safe_load(src.read_text())
    for m in d["models"]:
        if not m["urdf"].startswith("package://"):
            m["urdf"] = str(src.parent / m["urdf"])
    d.update(edits)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d))
    return p


def _unsolvable(tmp_path: Path) -> Path:
    """ur5-obstacles planned in steps of 1e-6: never solved within its 60 s (wall)."""
    return _problem(tmp_path, "slow.yaml", planner={"name": "birrt", "time_limit": 60, "clock": "wall",
                                                    "max_extension": 1e-6})


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# -- numeric flags ------------------------------------------------------------------------

@pytest.mark.parametrize("argv,message", [
    (["solve", "ur5-obstacles", "--seed", "-1"], "--seed: expected an integer >= 0 and < 2**63, got '-1'"),
    (["solve", "ur5-obstacles", "--seed", str(2 ** 63)], "--seed: expected an integer >= 0 and < 2**63"),
    (["solve", "ur5-obstacles", "--seed", "1.5"], "--seed: expected an integer"),
    (["solve", "ur5-obstacles", "--dt", "nan"], "--dt: expected a finite number > 0, got 'nan'"),
    (["solve", "ur5-obstacles", "--dt", "0"], "--dt: expected a finite number > 0, got '0'"),
    (["solve", "ur5-obstacles", "--time-limit", "inf"], "--time-limit: expected a finite number > 0"),
    (["solve", "ur5-obstacles", "--time-limit", "-2"], "--time-limit: expected a finite number > 0"),
    (["solve", "ur5-obstacles", "--sample-step=-inf"], "--sample-step: expected a finite number > 0"),
    (["solve", "ur5-obstacles", "--step", "1e-9"], "--step: expected a finite number >= 0.0001, got '1e-9'"),
    (["solve", "ur5-obstacles", "--velocity-scale", "nan"], "--velocity-scale: expected a finite number > 0"),
    (["solve", "ur5-obstacles", "--acceleration", "1,inf"], "--acceleration: expected finite numbers > 0"),
    (["solve", "ur5-obstacles", "--output"], "--output: expected one argument"),
    (["plot", "t.json", "-o", "p.png", "--dpi", "0"], "--dpi: expected an integer >= 1 and <= 600, got '0'"),
    (["plot", "t.json", "-o", "p.png", "--dpi", "100000"], "--dpi: expected an integer >= 1 and <= 600"),
])
def test_numeric_flags_are_finite_and_in_range(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"foliation: error: {message}" in err and "Traceback" not in err


def test_a_sample_step_beyond_the_path_file_limit_is_refused_unwritten(tmp_path, capsys):
    out = tmp_path / "p.json"
    assert main(["solve", "ur5-obstacles", "--sample-step", "1e-9", "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "foliation: error: --sample-step: 1e-09 gives the path" in err
    assert "more than a path file holds (1000000, foliation.problems.pathfile.MAX_SAMPLES)" in err
    assert "use --sample-step" in err and _files(tmp_path) == []


def test_a_dt_beyond_the_trajectory_limit_is_refused_before_retiming(tmp_path, capsys, monkeypatch):
    import foliation.optimization.trajectory as trajectory

    def never(*a, **k):
        raise AssertionError("retimed")
    monkeypatch.setattr(trajectory, "retime", never)
    out, tf = tmp_path / "p.json", tmp_path / "t.json"
    argv = ["solve", "ur5-obstacles", "--dt", "1e-12", "--trajectory", str(tf), "-o", str(out), "-q"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "foliation: error: --dt: 1e-12 s gives the trajectory" in err
    assert "(1000000, foliation.optimization.trajectory.MAX_TRAJECTORY_SAMPLES)" in err
    assert _files(tmp_path) == []  # neither the trajectory nor the path file


def test_a_dt_beyond_the_trajectory_limit_is_refused_after_retiming(tmp_path, capsys, monkeypatch):
    import foliation.cli.solve as solve
    import foliation.optimization.trajectory as trajectory

    monkeypatch.setattr(solve, "_duration_lower_bound", lambda *a: 0.0)  # only the exact count
    monkeypatch.setattr(trajectory, "MAX_TRAJECTORY_SAMPLES", 50)
    out, tf = tmp_path / "p.json", tmp_path / "t.json"
    assert main(["solve", "ur5-obstacles", "--trajectory", str(tf), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "foliation: error: --dt: the trajectory sampled every dt = 0.01 s would have more than 50 " \
           "samples" in err and "nothing written" in err
    assert _files(tmp_path) == []


def test_the_duration_bound_is_below_the_retimed_duration():
    import numpy as np

    from foliation.cli.solve import _duration_lower_bound
    from foliation.optimization.solution import solution
    from foliation.optimization.trajectory import RetimingOptions, retime
    from foliation.problems import load_problem

    spec = load_problem(resolve_problem("ur5-obstacles"))
    pb = spec.build()
    sol = solution(pb, pb.make_planner(None, spec.planner.options).solve(np.random.default_rng(2)),
                   np.random.default_rng(2), spec.optimization)
    for opts in (RetimingOptions(dt=0.01), RetimingOptions(dt=0.002, acceleration_limits=(20.0,) * 6),
                 RetimingOptions(corner_tolerance=0.0)):
        bound = _duration_lower_bound(sol, pb.space, opts)
        assert 0 < bound <= retime(sol.path, pb.space, opts).duration


# -- the time limit counts setup ----------------------------------------------------------

def test_setup_counts_against_the_time_limit(tmp_path, caplog):
    caplog.set_level("INFO", logger="foliation")
    goal = [1.57, -1.57, -1.8, 0, 0.8, 0]
    p = _problem(tmp_path, goals=[[goal[0] + 1e-5 * i, *goal[1:]] for i in range(500)])
    out = tmp_path / "p.json"
    assert main(["solve", str(p), "--time-limit", "0.01", "-o", str(out)]) == 1  # -q: no info
    assert "not solved: setup used the whole time limit" in caplog.text
    doc = json.loads(out.read_text())
    assert doc["solved"] is False and doc["stats"]["status"] == "time_limit"
    assert doc["stats"]["setup_time_s"] >= 0.01


@pytest.mark.parametrize("clock", ["cpu", "wall"])
def test_the_planner_gets_what_setup_left(tmp_path, monkeypatch, clock):
    from foliation.planners.problem import PlanningProblem

    given = []
    make = PlanningProblem.make_planner

    def spy(self, name=None, options=None, progress=None, **settings):
        given.append(options)
        return make(self, name, options, progress, **settings)
    monkeypatch.setattr(PlanningProblem, "make_planner", spy)
    out = tmp_path / "p.json"
    assert main(["solve", "ur5-obstacles", "--time-limit", "30", "--clock", clock, "-o", str(out), "-q"]) == 0
    setup = json.loads(out.read_text())["stats"]["setup_time_s"]
    assert 0 < setup < 30 and given[0].clock == clock
    assert given[0].time_limit == pytest.approx(30 - setup)


# -- outputs ------------------------------------------------------------------------------

def _refuses_before_planning(monkeypatch):
    from foliation.planners.problem import PlanningProblem

    def never(*a, **k):
        raise AssertionError("planned")
    monkeypatch.setattr(PlanningProblem, "make_planner", never)


@pytest.mark.parametrize("flag", ["-o", "--trajectory"])
def test_a_symbolic_link_output_is_refused_before_planning(tmp_path, capsys, monkeypatch, flag):
    _refuses_before_planning(monkeypatch)
    target = tmp_path / "target.json"
    target.write_text("keep")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert main(["solve", "ur5-obstacles", flag, str(link), "-q"]) == 2
    err = capsys.readouterr().err
    assert f"{str(link)!r} is a symbolic link (to {str(target)!r})" in err and "--force" in err
    assert link.is_symlink() and os.readlink(link) == str(target) and target.read_text() == "keep"


def test_force_writes_through_a_symbolic_link(tmp_path):
    target = tmp_path / "target.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target.name)  # relative, resolved from the link's folder
    assert main(["solve", "ur5-obstacles", "-o", str(link), "--force", "-q"]) == 0
    assert link.is_symlink() and os.readlink(link) == target.name
    assert json.loads(target.read_text())["solved"] is True
    assert _files(tmp_path) == ["link.json", "target.json"]
    dangling = tmp_path / "g.dot"  # a link to a file not there yet
    dangling.symlink_to(tmp_path / "new.dot")
    assert main(["graph", "grasp-ball", "-o", str(dangling)]) == 2
    assert not (tmp_path / "new.dot").exists()
    assert main(["graph", "grasp-ball", "-o", str(dangling), "--force"]) == 0
    assert dangling.is_symlink()
    assert (tmp_path / "new.dot").read_text().startswith("digraph")


def test_a_folder_is_never_replaced(tmp_path, capsys, monkeypatch):
    _refuses_before_planning(monkeypatch)
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / "inside").write_text("x")
    (tmp_path / "link").symlink_to(folder)
    for argv in (["-o", str(folder)], ["-o", str(folder), "--force"], ["--trajectory", str(folder)],
                 ["-o", str(tmp_path / "link"), "--force"], ["-o", str(tmp_path / "new") + "/"]):
        assert main(["solve", "ur5-obstacles", "-q", *argv]) == 2
        assert "is a folder; give a file name" in capsys.readouterr().err
    assert _files(folder) == ["inside"] and _files(tmp_path) == ["link", "out"]


def test_a_fifo_is_refused_or_written_into_with_force(tmp_path, capsys):
    fifo = tmp_path / "g.dot"
    os.mkfifo(fifo)
    assert main(["graph", "grasp-ball", "-o", str(fifo)]) == 2
    assert "is a FIFO; it is not replaced (--force writes into it)" in capsys.readouterr().err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    assert main(["graph", "grasp-ball", "-o", str(fifo), "--force"]) == 0
    reader.join(timeout=30)
    assert got and got[0].startswith(b"digraph")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and _files(tmp_path) == ["g.dot"]


def _null_device(tmp_path: Path) -> Path:
    """A character device to write into: as root a private copy of /dev/null (whatever the
    code does, the system's stays whole), else /dev/null itself (its folder is read only)."""
    if os.geteuid() != 0:
        return Path("/dev/null")
    dev = tmp_path / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except OSError as exc:
        pytest.skip(f"cannot make a device: {exc}")
    return dev


def test_a_device_is_refused_or_written_into_with_force(tmp_path, capsys):
    dev = _null_device(tmp_path)
    assert main(["solve", "ur5-obstacles", "-o", str(dev), "-q"]) == 2
    assert f"{str(dev)!r} is a character device; it is not replaced" in capsys.readouterr().err
    assert main(["solve", "ur5-obstacles", "-o", str(dev), "--force", "-q"]) == 0
    assert stat.S_ISCHR(os.lstat(dev).st_mode) and os.stat(dev).st_rdev == os.makedev(1, 3)


def test_a_missing_or_unusable_folder_is_named(tmp_path, capsys, monkeypatch):
    _refuses_before_planning(monkeypatch)
    assert main(["solve", "ur5-obstacles", "-o", str(tmp_path / "no" / "p.json"), "-q"]) == 2
    assert f"folder {str(tmp_path / 'no')!r} does not exist" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["solve", "ur5-obstacles", "-o", str(tmp_path / "file" / "p.json"), "-q"]) == 2
    assert "cannot be written" in capsys.readouterr().err
    assert _files(tmp_path) == ["file"]


def test_a_read_only_folder_is_named(tmp_path, capsys, monkeypatch):
    _refuses_before_planning(monkeypatch)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    if os.geteuid() == 0:  # root may write anywhere: the folder answers as it would to a user
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, mode, **k: False if str(p) == str(ro) else real(p, mode, **k))
    try:
        assert main(["solve", "ur5-obstacles", "-o", str(ro / "p.json"), "-q"]) == 2
        assert f"folder {str(ro)!r} is not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o755)


def test_a_folder_refusing_files_at_write_time_is_named(tmp_path, capsys, monkeypatch):
    import tempfile

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(tempfile, "mkstemp", denied)
    assert main(["graph", "grasp-ball", "-o", str(tmp_path / "g.dot")]) == 2
    err = capsys.readouterr().err
    assert f"cannot create a file in folder {str(tmp_path)!r}: Permission denied" in err
    assert _files(tmp_path) == []


def test_outputs_are_checked_again_at_write_time(tmp_path, capsys, monkeypatch):
    from foliation.planners.problem import PlanningProblem

    out, target = tmp_path / "p.json", tmp_path / "elsewhere.json"
    target.write_text("keep")
    make = PlanningProblem.make_planner

    def make_then_link(self, *a, **k):  # the name is taken while planning
        out.symlink_to(target)
        return make(self, *a, **k)
    monkeypatch.setattr(PlanningProblem, "make_planner", make_then_link)
    assert main(["solve", "ur5-obstacles", "-o", str(out), "-q"]) == 2
    assert "is a symbolic link" in capsys.readouterr().err
    assert out.is_symlink() and target.read_text() == "keep"
    assert _files(tmp_path) == ["elsewhere.json", "p.json"]


def test_plot_output_is_checked_and_written_whole(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    tf = tmp_path / "t.json"
    assert main(["solve", "ur5-obstacles", "-o", str(tmp_path / "p.json"), "--trajectory", str(tf)]) == 0
    target = tmp_path / "real.png"
    link = tmp_path / "plot.png"
    link.symlink_to(target)
    assert main(["plot", str(tf), "-o", str(link)]) == 2
    assert "is a symbolic link" in capsys.readouterr().err and not target.exists()
    assert main(["plot", str(tf), "-o", str(link), "--force", "--dpi", "20"]) == 0
    assert link.is_symlink() and target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", str(tf), "-o", str(tmp_path / "p.nope")]) == 2
    assert _files(tmp_path) == ["p.json", "plot.png", "real.png", "t.json"]


def test_write_text_atomic_replaces_only_regular_files(tmp_path, monkeypatch):
    (tmp_path / "dir").mkdir()
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "file").write_text("old")
    (tmp_path / "link").symlink_to(tmp_path / "file")
    for name, kind in (("dir", "folder"), ("fifo", "FIFO"), ("link", "symbolic link")):
        with pytest.raises(OutputError, match=f"is a {kind}; only a regular file is replaced") as e:
            write_text_atomic(tmp_path / name, "new")
        assert isinstance(e.value, OSError) and isinstance(e.value, FoliationError)
    assert (tmp_path / "file").read_text() == "old" and (tmp_path / "link").is_symlink()

    def interrupted(fd):
        raise KeyboardInterrupt
    monkeypatch.setattr(os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_text_atomic(tmp_path / "file", "new")
    assert (tmp_path / "file").read_text() == "old"
    assert _files(tmp_path) == ["dir", "fifo", "file", "link"]  # no temporary left


# -- interrupts ---------------------------------------------------------------------------

@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_solve_stops_on_a_signal_even_when_sigint_was_ignored(tmp_path, sig, code):
    problem, out = _unsolvable(tmp_path), tmp_path / "out" / "p.json"
    out.parent.mkdir()
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen(  # as a shell starts a background job: SIGINT ignored
        [sys.executable, "-m", "foliation", "-v", "solve", str(problem), "-o", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stderr], daemon=True).start()
    try:
        seen = []
        while not any("planning:" in x for x in seen):  # setup done, the planner is running
            seen.append(lines.get(timeout=60))
        proc.send_signal(sig)
        assert proc.wait(timeout=30) == code
    finally:
        proc.kill()
        proc.wait()
    rest = []
    while not lines.empty():
        rest.append(lines.get())
    assert any(f"interrupted ({signal.Signals(sig).name})" in x for x in rest), rest
    assert _files(out.parent) == [] and proc.stdout.read() == ""  # nothing, not even a temporary


def test_main_restores_the_signal_handlers(tmp_path):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(["solve", "ur5-obstacles", "-o", str(tmp_path / "p.json"), "-q"]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
