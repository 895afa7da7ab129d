"""Tables of the side-by-side runs (``compare.py``) and ``results/SUMMARY.md``, generated
from the JSON results files only: every figure of the tables and of the footnotes is read
or computed from the runs those files hold. Never edit SUMMARY.md by hand: run

    python benchmarks/summary.py                       # results/compare-full.json -> SUMMARY.md
    python benchmarks/summary.py --inputs compare-quick --output /tmp/s.md

``compare.py`` writes its own ``.md`` with :func:`render_tables`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from common import RESULTS  # noqa: E402

DEFAULT_INPUTS = ["compare-full"]

# Where HPP's side differs from ours; {placeholders} are filled from the results.
FOOTNOTES = {
    "pairs": "pyhpp 9.0.2 cannot set a transition's own collision pairs (no "
             "GraphPathValidation in its bindings): its validation checks the held object "
             "against the fingers (a 2.5 mm gap for the ball), which slows its continuous "
             "(Dichotomy) validation down; ours excludes the gripper-object pairs on the "
             "transitions that hold the object.",
    "bracket": "{bracket}",
    "dropped": "HPP with the {dropped} collision pairs between the gripper's joint (the "
               "wrist's last joint: wrist, fingers) and the ball removed before the problem "
               "is made (`hpp_solve.py --drop-gripper-object-pairs`). UNSOUND: the gripper "
               "may then pass through the ball in every state, not only while holding it. "
               "It brackets what per-transition pairs would save HPP; not a like-for-like "
               "row. Its re-check (second table) runs without those pairs too.",
    "factory": "HPP's graph is made by pyhpp's ConstraintGraphFactory from the same gripper, "
               "handle and contact surfaces (placement complement kept from "
               "grasp-while-placed to preplacement, as ours; loops of weight 0 on both "
               "sides). It differs from ours in: its contact placement leaves the ball "
               "0.07 mm above the ground; HPP's Dichotomy checks collisions only, not joint "
               "bounds, and its Discretized checks bounds at its samples only, so HPP's raw "
               "paths can carry the held ball past its +-0.4 m x or y bound ({excursions}; "
               "largest excursion past any joint bound over the {samples} samples of each "
               "raw path). Ours refuses paths that leave the bounds.",
    "ur3": "As HPP's benchmark: graph of pyhpp's ConstraintGraphFactory with the placements "
           "given as constraints, plus level-set transitions (weight 10) that ours does not "
           "have (ours takes a chain's new leaf from a node of another component with "
           "probability 0.9 instead). HPP's benchmark uses the path projector step 0.01, "
           "ur3-spheres.yaml 0.1: one row per step, both sides at each ({ur3}). HPP's own "
           "script assigns its validation and projector as attributes, which pyhpp ignores; "
           "here they are set.",
    "construction": "As HPP's benchmark (construction-set-mrrt): the whole graph of pyhpp's "
                    "factory with HPP's possible grasps, SecurityMargins with a 2 cm default "
                    "(HPP applies it inside each arm too, ours between different models only), "
                    "Progressive validation with tolerance 0.02 (HPP tolerates that much "
                    "penetration along paths; ours is certified, margins kept), projector 0.05.",
}


def fmt(x, digits=3):
    if x is None:
        return "-"
    return f"{x:.{digits}g}"


def _median(xs):
    xs = [x for x in xs if isinstance(x, (int, float))]
    return float(np.median(xs)) if xs else None


def _validation(row, side):
    v = row["hpp_validation"] if side == "hpp" else row["our_validation"]
    if v == "discretized":
        v += f" {row['step']:g}"
    if side == "hpp" and row.get("hpp_variant") == "drop-pairs":
        v += ", gripper-ball pairs dropped"
    return v


def _projector(row):
    """Path projector step of each side, from the runs (``-`` on motion problems)."""
    if row["planner"] != "manipulation":
        return "-"
    h = {(r.get("projector") or {}).get("step") for r in row.get("hpp_runs") or []} - {None}
    o = {r.get("projector_step") for r in row.get("our_runs") or []} - {None}
    hs = "/".join(f"{x:g}" for x in sorted(h)) or None
    os_ = "/".join(f"{x:g}" for x in sorted(o)) or None
    if hs is None or hs == os_:
        return os_ or "-"
    return f"{hs} / {os_}"


def _label(row, marks):
    note = "".join(f" ({n})" for n in sorted(marks[k] for k in row["footnotes"]))
    return (f"| {row['problem']} | {row['planner']} | {_validation(row, 'hpp')}{note} | "
            f"{_validation(row, 'ours')} | {_projector(row)} | {row['budget_cpu_s']:g}")


def _excursions(row):
    """Solved HPP raw paths past a bound (> 0.1 mm): count, solved, min and max (m)."""
    runs = [r for r in row.get("hpp_runs") or [] if r.get("solved")]
    exc = [r["raw_bound_excursion"] for r in runs if isinstance(r.get("raw_bound_excursion"), (int, float))]
    past = [e for e in exc if e > 1e-4]
    coords = sorted({r.get("raw_bound_excursion_coordinate") for r in runs
                     if (r.get("raw_bound_excursion") or 0) > 1e-4} - {None})
    return len(past), len(exc), (min(past) if past else None), (max(past) if past else None), coords


def _coordinate(name):
    """``pokeball/root_joint[1]`` -> ``pokeball y`` (translation of a free-flyer)."""
    for i, axis in enumerate("xyz"):
        if name.endswith(f"/root_joint[{i}]"):
            return name.split("/")[0] + " " + axis
    return name


def _row_name(row):
    v = row["hpp_validation"] + (f" {row['step']:g}" if row["step"] else "")
    return f"{row['problem']} {v}"


def _find(rows, problem, hval, variant=None, projector=None):
    for r in rows:
        if (r["problem"] == problem and r["hpp_validation"] == hval and r.get("hpp_variant") == variant
                and (projector is None or r.get("projector_step") == projector)):
            return r
    return None


def _fill(key, rows, samples):
    """A footnote's text with its figures, from the rows of the same results."""
    text = FOOTNOTES[key]
    if key == "bracket":
        cert = _find(rows, "grasp-ball", "dichotomy")
        drop = _find(rows, "grasp-ball", "dichotomy", "drop-pairs")
        disc = _find(rows, "grasp-ball", "discretized")
        parts = [f"The ratio of this row mostly measures pyhpp's missing per-transition path "
                 f"validation (footnote on the pairs)."]
        if drop and drop["hpp"]:
            parts.append(
                f"Bracket: with the gripper-ball pairs dropped on HPP's side (unsound, the row "
                f"marked so), HPP solves {drop['hpp']['solved']}/{drop['hpp']['runs']} with a "
                f"median of {fmt(drop['hpp']['cpu_median_s'])} s against our "
                f"{fmt(drop['ours']['cpu_median_s'])} s in the same invocation (ratio "
                f"{fmt(drop['ratio'])}), against {fmt(cert['hpp']['cpu_median_s'])} s with the "
                f"pairs (ratio {fmt(cert['ratio'])}).")
        if disc and disc["hpp"]:
            parts.append(f"Like for like with discretized {disc['step']:g} on both sides (the "
                         f"grasp-ball discretized row) the ratio is {fmt(disc['ratio'])}.")
        return " ".join(parts)
    if key == "dropped":
        drop = _find(rows, "grasp-ball", "dichotomy", "drop-pairs")
        n = {r.get("dropped_collision_pairs") for r in (drop or {}).get("hpp_runs") or []} - {None}
        return text.format(dropped="/".join(str(x) for x in sorted(n)) or "?")
    if key == "factory":
        figs = []
        for r in rows:
            if not r["problem"].endswith("-factory") or not r["hpp"]:
                continue
            k, n, lo, hi, coords = _excursions(r)
            if k:
                by = f"{100 * hi:.2g} cm" if k == 1 else f"{100 * lo:.2g} to {100 * hi:.2g} cm"
                figs.append(f"{_row_name(r)}: {k} of {n} solved raw paths, by {by} "
                            f"({', '.join(_coordinate(c) for c in coords)})")
            else:
                figs.append(f"{_row_name(r)}: none of {n} solved raw paths past 0.1 mm")
        return text.format(excursions="; ".join(figs) or "no factory row", samples=samples)
    if key == "ur3":
        a, b = _find(rows, "ur3-spheres", "dichotomy", projector=0.01), _find(rows, "ur3-spheres", "dichotomy", projector=0.1)
        if a and b and a["hpp"] and b["hpp"]:
            figs = (f"ratio {fmt(a['ratio'])} at 0.01, {fmt(b['ratio'])} at 0.1; from 0.01 to 0.1 "
                    f"HPP's median goes from {fmt(a['hpp']['cpu_median_s'])} s to "
                    f"{fmt(b['hpp']['cpu_median_s'])} s, ours from {fmt(a['ours']['cpu_median_s'])} s "
                    f"to {fmt(b['ours']['cpu_median_s'])} s")
        else:
            figs = "one of the two rows missing in these results"
        return text.format(ur3=figs)
    return text


MAIN_HEADER = ("| problem | planner | HPP validation | our validation | projector step | budget (s) | "
               "HPP solved | ours solved | HPP planning CPU (s) | our planning CPU (s) | ratio | "
               "HPP process CPU (s) | our process CPU (s) | process ratio | HPP opt. CPU (s) | "
               "our opt. CPU (s) | HPP arm length (rad) | our arm length (rad) | nodes HPP / ours |")
DETAIL_HEADER = ("| problem | planner | HPP validation | our validation | projector step | budget (s) | "
                 "HPP CPU max | our CPU max | HPP wall median | our wall median | "
                 "HPP process CPU max | our process CPU max | HPP setup CPU | our setup CPU | "
                 "HPP length / optimized (HPP metric) | our length / optimized (our metric) | "
                 "arm length from every other sample, HPP / ours (rad) | "
                 "HPP final paths refused by HPP's re-check |")


COMMON_HEADER = ("| problem | planner | HPP validation | our validation | projector step | "
                 "robot joint length HPP / ours (rad, m) | ours / HPP | object travel HPP / ours (m) | "
                 "changes of state HPP / ours (median; runs per count) | "
                 "trajectory duration HPP / ours (s) | stops HPP / ours | opt. CPU HPP / ours (s) |")


def _counts(side) -> str:
    c = (side or {}).get("common_state_changes_counts") or {}
    return ", ".join(f"{k}: {v}" for k, v in c.items()) or "-"


def render_common(rows) -> list[str]:
    """The common metric of both sides' final paths, measured by ``compare.py`` from their
    samples with one function (``metrics.common_metrics``)."""
    out = []
    for r in rows:
        h, u = r["hpp"] or {}, r["ours"] or {}

        def g(side, key):
            return fmt(side.get(key)) if side else "-"
        hl, ul = h.get("common_robot_length_median"), u.get("common_robot_length_median")
        ratio = fmt(ul / hl) if hl and ul else "-"
        out.append(
            f"| {r['problem']} | {r['planner']} | {r['hpp_validation']}{' (' + r['hpp_variant'] + ')' if r.get('hpp_variant') else ''} | "
            f"{r['our_validation']} | {_projector(r)} | {g(h, 'common_robot_length_median')} / "
            f"{g(u, 'common_robot_length_median')} | {ratio} | "
            f"{g(h, 'common_object_translation_median_m')} / {g(u, 'common_object_translation_median_m')} | "
            f"{g(h, 'common_state_changes_median')} ({_counts(h)}) / "
            f"{g(u, 'common_state_changes_median')} ({_counts(u)}) | "
            f"{g(h, 'common_trajectory_duration_median_s')} / {g(u, 'common_trajectory_duration_median_s')} | "
            f"{g(h, 'common_trajectory_stops_median')} / {g(u, 'common_trajectory_stops_median')} | "
            f"{g(h, 'optimization_cpu_median_s')} / {g(u, 'optimization_cpu_median_s')} |")
    return out


COMMON_TEXT = (
    "The common metric, both sides measured the same way: each child writes the samples of "
    "its final path ({samples} evenly spaced parameters), and `compare.py` measures them "
    "with one function (`metrics.common_metrics`, built on `foliation.paths.metrics` and "
    "`foliation.optimization.trajectory.retime`): the summed joint-space length of every "
    "robot (unweighted, radians and metres), the distance travelled by the objects' roots, "
    "the changes of state between consecutive samples (each sample's state by the "
    "foliation graph's `state_of`), and the duration and stops of the time-optimal "
    "trajectory through the samples under the same default velocity and acceleration "
    "limits, at rest wherever the state changes (medians over the solved runs).")


def render_rows(rows, marks):
    main, detail = [], []
    for r in rows:
        for k in r["footnotes"]:
            marks.setdefault(k, len(marks) + 1)
        h, u = r["hpp"], r["ours"]

        def g(side, key):
            return fmt(side.get(key)) if side else "-"
        lab = _label(r, marks)
        main.append(
            f"{lab} | {h['solved'] if h else '-'}/{h['runs'] if h else '-'} | {u['solved']}/{u['runs']} | "
            f"{g(h, 'cpu_median_s')} | {g(u, 'cpu_median_s')} | {fmt(r['ratio'])} | "
            f"{g(h, 'process_cpu_median_s')} | {g(u, 'process_cpu_median_s')} | {fmt(r.get('process_ratio'))} | "
            f"{g(h, 'optimization_cpu_median_s')} | {g(u, 'optimization_cpu_median_s')} | "
            f"{g(h, 'arm_length_median_rad')} | {g(u, 'arm_length_median_rad')} | "
            f"{g(h, 'nodes_median')} / {g(u, 'nodes_median')} |")
        detail.append(
            f"{lab} | {g(h, 'cpu_max_s')} | {g(u, 'cpu_max_s')} | {g(h, 'wall_median_s')} | "
            f"{g(u, 'wall_median_s')} | {g(h, 'process_cpu_max_s')} | {g(u, 'process_cpu_max_s')} | "
            f"{g(h, 'setup_cpu_median_s')} | {g(u, 'setup_cpu_median_s')} | "
            f"{g(h, 'length_median')} / {g(h, 'length_optimized_median')} | "
            f"{g(u, 'length_median')} / {g(u, 'length_optimized_median')} | "
            f"{g(h, 'arm_length_half_samples_median_rad')} / {g(u, 'arm_length_half_samples_median_rad')} | "
            f"{_refused(r)} |")
    return main, detail


def _refused(row):
    """HPP's solved runs whose final path has samples its own re-check refuses
    (``isConfigValid``: collision or joint bound), of the solved runs, and how many of
    them for a joint bound only."""
    runs = [r for r in row.get("hpp_runs") or [] if r.get("solved")]
    if not runs:
        return "-"
    bad, bounds = 0, 0
    for r in runs:
        c = r.get("path_check_optimized") or r.get("path_check") or {}
        if c.get("invalid"):
            bad += 1
            bounds += c.get("out_of_bounds") == c.get("invalid")
    return f"{bad}/{len(runs)}" + (f" ({bounds} bounds only)" if bad else "")


def _convergence(rows):
    """Largest relative difference, over every solved run, between the arm length from
    all samples and from every other sample."""
    worst = 0.0
    for r in rows:
        for run in (r.get("hpp_runs") or []) + (r.get("our_runs") or []):
            a, b = run.get("arm_length_rad"), run.get("arm_length_rad_half_samples")
            if run.get("solved") and a and b is not None:
                worst = max(worst, abs(a - b) / a)
    return worst


def _our_excursion(rows):
    xs = [run.get("bound_excursion") for r in rows for run in r.get("our_runs") or []
          if run.get("solved") and isinstance(run.get("bound_excursion"), (int, float))]
    return (max(xs) if xs else None), len(xs)


def _measured(rows):
    """Medians of the measurement CPU taken out of the whole process (each side)."""
    h = _median([run.get("measurement_cpu_s") for r in rows for run in r.get("hpp_runs") or []])
    o = _median([run.get("measurement_cpu_s") for r in rows for run in r.get("our_runs") or []])
    return h, o


DEFINITIONS = (
    "CPU seconds; medians over all runs with failures counted at the budget (planning CPU), "
    "ratios are ours over HPP's. *Planning CPU*: each side's own clock around the planner "
    "only. *Process CPU*: user + system time of the whole child process from start to exit "
    "(`resource.getrusage(RUSAGE_CHILDREN)` around it, in `compare.py`): interpreter start, "
    "imports, loading and building the problem, planning, path optimization; the CPU the "
    "child then spends measuring its paths (re-sampling, HPP's re-check; `measurement_cpu_s`, "
    "median {meas_h} s for HPP, {meas_o} s for ours) is taken out. *Opt. CPU*: each side's "
    "path optimizer (ours: random shortcut and partial shortcut, along transitions on "
    "manipulation problems, the problem file's iterations, as `foliation solve`; HPP: "
    "`core.RandomShortcut` on ur5-obstacles, `manipulation.RandomShortcut` on the others), "
    "median over the solved runs. *Arm length*: the common metric of path length, the robot "
    "arm's joint-space length in radians, summed |difference| of the arm's 6 joint "
    "coordinates between consecutive samples of the final optimized path at {samples} "
    "evenly spaced parameters of that path (the same function on both sides; "
    "`path_metrics` in `hpp/hpp_solve.py` and `ours_solve.py`); the same length from every "
    "other sample differs by at most {conv:.2%} in any run (sampling converged). Each "
    "side's own length (its configuration-space metric, not comparable across sides) is in "
    "the second table. Every final path of ours stays within the joint bounds (largest "
    "excursion {our_exc} m over {our_n} solved runs).")


def render_tables(named_payloads) -> str:
    """The two tables and the footnotes, for the rows of one or more results files."""
    rows, samples = [], None
    for _, p in named_payloads:
        rows.extend(p["rows"])
        samples = samples or p.get("samples")
    marks = {}
    main, detail = render_rows(rows, marks)
    meas_h, meas_o = _measured(rows)
    our_exc, our_n = _our_excursion(rows)
    lines = [DEFINITIONS.format(meas_h=fmt(meas_h), meas_o=fmt(meas_o), samples=samples or "?",
                                conv=_convergence(rows), our_exc=fmt(our_exc), our_n=our_n), "",
             MAIN_HEADER, "|" + "---|" * MAIN_HEADER.count(" | ") + "---|", *main, "",
             "Maximum CPU, wall-clock median (planning), maximum process CPU, the CPU of loading "
             "and building the problem, each side's own path length before and after its "
             "optimizer (medians over the solved runs), the arm length from every other "
             "sample, and HPP's final (optimized) paths with samples that HPP's own "
             "`isConfigValid` refuses, of the " + str(samples or "?") + " re-checked (ours are "
             "not re-checked here: `check_solutions.py` runs `foliation check` on them):", "",
             DETAIL_HEADER, "|" + "---|" * DETAIL_HEADER.count(" | ") + "---|", *detail, ""]
    common = render_common(rows)
    if any(r["ours"].get("common_robot_length_median") is not None for r in rows if r.get("ours")):
        lines += [COMMON_TEXT.format(samples=samples or "?"), "",
                  COMMON_HEADER, "|" + "---|" * COMMON_HEADER.count(" | ") + "---|", *common, ""]
    lines += [f"({n}) {_fill(k, rows, samples)}" for k, n in marks.items()]
    return "\n".join(lines) + "\n"


def render_summary(named_payloads, command: str) -> str:
    heads = []
    for name, p in named_payloads:
        m, src = p["machine"], p.get("foliation_source") or {}
        commit = src.get("commit") or "unknown"
        heads.append(
            f"- `{name}.json`: foliation source measured at commit **{commit}**"
            f"{' (with uncommitted changes)' if src.get('dirty') else ''} (`{src.get('path')}`, "
            f"a git worktree of that commit), benchmark scripts at commit {m['commit']}; "
            f"{p['seeds']} seeds per row (seeds 1..{p['seeds']}); {m['date']}; {m['cpus']} CPUs "
            f"(shared), {m['machine']}, Python {m['python']}; command: `{p.get('command')}`")
    hpp = sorted({r.get("hpp_version") for _, p in named_payloads for row in p["rows"]
                  for r in row.get("hpp_runs") or []} - {None})
    return "\n".join([
        f"# Side-by-side results: foliation vs HPP {'/'.join(hpp) or '?'}", "",
        f"Generated by `{command}` from the JSON results files below; do not edit by hand. "
        "Each run is its own process, HPP's run and ours interleaved per seed, equal CPU "
        "budgets, the same problem on both sides (grasp-ball-in-box posed on HPP's side as "
        "`grasp-ball-in-box.yaml`: pregrasp 10 cm, lift to z = 0.125, no complement on the "
        "lift).", "", *heads, "",
        render_tables(named_payloads).rstrip("\n"), "",
        "Reproduce: `bash benchmarks/hpp/setup_hpp.sh`, `git worktree add /tmp/bench-src "
        "COMMIT`, then the command above, then `python benchmarks/summary.py`.", ""])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--inputs", nargs="+", default=DEFAULT_INPUTS,
                    help="results names (results/NAME.json) whose rows make the tables")
    ap.add_argument("--output", default=str(RESULTS / "SUMMARY.md"))
    args = ap.parse_args(argv)
    named = [(n, json.loads((RESULTS / f"{n}.json").read_text())) for n in args.inputs]
    command = "python benchmarks/summary.py"
    if args.inputs != DEFAULT_INPUTS:
        command += " --inputs " + " ".join(args.inputs)
    Path(args.output).write_text(render_summary(named, command))
    print(f"written {args.output}")


if __name__ == "__main__":
    main()
