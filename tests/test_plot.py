"""`foliation plot`: a PNG of positions and velocities, from JSON or CSV trajectories."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from foliation.cli.main import main
from foliation.errors import MissingExtraError
from foliation.optimization.trajectory import RetimingOptions, retime, write_trajectory
from foliation.paths.path import PathVector, StraightPath
from foliation.problems import load_problem, resolve_problem

pytest.importorskip("matplotlib", reason="plots need the plot extra (matplotlib)")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def trajectory_files(tmp_path_factory):
    problem = load_problem(resolve_problem("ur5-obstacles")).build()
    space = problem.space
    q0, q2 = problem.q_init, problem.q_goals[0]
    q1 = space.interpolate(q0, q2, 0.5)
    q1[2] += 0.3
    path = PathVector(space, [StraightPath(space, q0, q1), StraightPath(space, q1, q2)])
    traj = retime(path, space, RetimingOptions(method="trapezoid"), transitions=["approach", None],
                  problem="ur5-obstacles")
    folder = tmp_path_factory.mktemp("plot")
    write_trajectory(traj, folder / "traj.json")
    write_trajectory(traj, folder / "traj.csv")
    return folder


@pytest.mark.parametrize("name", ["traj.json", "traj.csv"])
def test_plot_writes_a_png(trajectory_files, tmp_path, name, capsys):
    out = tmp_path / "plot.png"
    assert main(["plot", str(trajectory_files / name), "-o", str(out)]) == 0
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 20_000
    from PIL import Image

    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape[0] > 600 and img.shape[1] > 800
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # curves, not a blank page
    assert "samples" in capsys.readouterr().out


def test_plot_other_formats(trajectory_files, tmp_path):
    assert main(["plot", str(trajectory_files / "traj.json"), "-o", str(tmp_path / "p.svg"),
                 "--title", "two segments"]) == 0
    assert "<svg" in (tmp_path / "p.svg").read_text()[:2000]


def test_plot_bad_input(trajectory_files, tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none.json"), "-o", str(tmp_path / "p.png")]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["plot", str(trajectory_files / "traj.json")]) == 2  # -o is required
    assert main(["plot", str(trajectory_files / "traj.json"), "-o", str(tmp_path / "p.nope")]) == 2


def test_plot_without_matplotlib_names_the_extra(trajectory_files, tmp_path, monkeypatch):
    from foliation.cli.plot import plot_trajectory
    from foliation.optimization.trajectory import read_trajectory

    traj = read_trajectory(trajectory_files / "traj.json")
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingExtraError, match=r"foliation\[plot\]"):
        plot_trajectory(traj, tmp_path / "p.png")
