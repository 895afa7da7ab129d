"""Plan, retime and look: a time-optimal trajectory along the planned path, its plot, and
the path in the web viewer.

Run: python examples/03_view_and_retime.py [--seed N] [--out DIR] [--view] [--port N]

Needs the extras `trajectory` (toppra; without it a trapezoidal profile is used), `plot`
(matplotlib) and, for --view, `viewer` (viser): pip install 'foliation[viewer,trajectory,plot]'.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from foliation.optimization.shortcut import ShortcutOptions, random_shortcut
from foliation.optimization.trajectory import RetimingOptions, read_trajectory, retime, write_trajectory
from foliation.planners.rrt import make_planner
from foliation.problems import load_problem, resolve_problem


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=".", help="folder for traj.json, traj.csv and traj.png")
    ap.add_argument("--view", action="store_true", help="play the trajectory in the web viewer")
    ap.add_argument("--port", type=int, default=8080)
    args = ap.parse_args()

    spec = load_problem(resolve_problem("ur5-obstacles"))
    problem = spec.build()
    rng = np.random.default_rng(args.seed)
    result = make_planner("birrt", problem, spec.planner.options).solve(rng)
    if not result.solved:
        raise SystemExit(f"not solved: {result.status.value}")
    path = random_shortcut(problem, result.path, rng, ShortcutOptions(50))

    # q(t) = path(s(t)): the validated path itself, at rest at every waypoint
    traj = retime(path, problem.space, RetimingOptions(dt=0.01, acceleration_scale=2.0),
                  problem=spec.name)
    print(f"path length {path.length:.3f}, {len(path)} segments -> {traj.duration:.2f} s "
          f"({traj.method}, {traj.stats['cpu_time_s'] * 1e3:.0f} ms CPU)")
    worst_v = np.max(np.abs(traj.v) / traj.velocity_limit)
    worst_a = np.max(np.abs(traj.a) / traj.acceleration_limit)
    print(f"largest fraction of the limits used: velocity {worst_v:.3f}, acceleration {worst_a:.3f}")
    on_path = max(problem.space.distance(path(s), q) for s, q in zip(traj.s, traj.q))
    print(f"largest distance between q(t) and path(s(t)): {on_path:.1e}")

    out = Path(args.out)
    write_trajectory(traj, out / "traj.json")
    write_trajectory(traj, out / "traj.csv")
    assert np.array_equal(read_trajectory(out / "traj.csv").q, traj.q)  # lossless round trip
    try:
        from foliation.cli.plot import plot_trajectory

        plot_trajectory(traj, out / "traj.png")
        print(f"wrote {out / 'traj.json'}, {out / 'traj.csv'} and {out / 'traj.png'}")
    except ImportError as exc:  # MissingExtraError is an ImportError
        print(f"wrote {out / 'traj.json'} and {out / 'traj.csv'}; no plot: {exc}")

    if args.view:
        from foliation.viewer import Viewer

        with Viewer(problem.robot, problem.space, port=args.port) as viewer:
            viewer.play(traj)  # in real time; viewer.play(path) plays the path parameter
            print(f"viewer at {viewer.url} (Ctrl-C to stop)")
            try:
                viewer.wait()
            except KeyboardInterrupt:
                pass


if __name__ == "__main__":
    main()
