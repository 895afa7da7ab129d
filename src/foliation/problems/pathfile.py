"""The path file: a JSON description of a planned path that other tools can read.

Schema 1 (all configurations are lists of floats in ``layout`` order, quaternions x, y,
z, w; path parameters ``t`` are in the weighted distance of the configuration space)::

    {
      "schema": 1,
      "problem": "ur5-obstacles",            # problem name
      "problem_file": "/abs/path.yaml",      # file it was solved from, if any
      "solved": true,
      "seed": 0,
      "layout": [{"name": "ur5/shoulder_pan_joint", "type": "revolute",
                  "q_offset": 0, "nq": 1, "nv": 1}, ...],
      "q_init": [...], "q_goals": [[...]],
      "waypoints": [[...], ...],             # segment ends: path = straight segments between them
      "segments": [{"t0": 0.0, "t1": 0.42}, ...],
                       # manipulation adds "transition", "state" (containing state),
                       # "reversed", "partial" (only when true) and
                       # "waypoints": [first, last] waypoint indices
      "samples.states": [...],               # manipulation: state of each sample
      "length": 1.93,
      "samples": {"step": 0.01, "t": [...], "q": [[...], ...]},   # first and last included
      "stats": {"wall_time_s": ..., "cpu_time_s": ..., "iterations": ..., "nodes": ...,
                "collision_checks": ..., "components": ..., "length_before_optimization": ...,
                "goals_sampled": ...,   # goal configurations drawn from goal sets, if any
                "optimization": {...},  # foliation solve: CPU, budget, attempts, corners rounded
                "metrics": {...},       # the common metric (foliation.paths.metrics)
                "trajectory": {...}},   # with --trajectory: duration_s, stops, method
      "roadmap": {"nodes": [[...], ...], "edges": [[i, j], ...]}  # only with --roadmap
    }

An unsolved run writes ``solved: false`` with empty ``waypoints``, ``segments`` and
``samples``, and its statistics. Files are written atomically.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from foliation.configuration.space import ConfigurationSpace
from foliation.errors import FoliationError, PathFileError
from foliation.fileio import load_json, read_text, write_text_atomic
from foliation.inputs import check_document
from foliation.paths.path import Path as GeoPath
from foliation.paths.path import PathVector, StraightPath
from foliation.planners.result import PlanningResult

if TYPE_CHECKING:
    from foliation.problems.pathfile_schema import PathFile

__all__ = [
    "PATH_SCHEMA",
    "layout_of",
    "path_document",
    "path_from_document",
    "read_path_file",
    "checked_path_document",
    "PathFile",
    "MAX_SAMPLES",
    "segment_pieces",
    "write_path_file",
]

PATH_SCHEMA = 1

MAX_SAMPLES = 1_000_000
"""Most samples (and waypoints, and roadmap nodes) a path file may hold."""


_SCHEMA_NAMES = ("PathFile", "SegmentEntry", "Samples", "RoadmapEntry", "TransitionStatsEntry", "StatsEntry")
"""The sections of the path file's schema, in :mod:`foliation.problems.pathfile_schema`
(imported when a path file is read: writing one needs none of them)."""


def __getattr__(name: str) -> Any:
    if name in _SCHEMA_NAMES:
        from foliation.problems import pathfile_schema

        return getattr(pathfile_schema, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def layout_of(space: ConfigurationSpace) -> list[dict[str, Any]]:
    """One entry per joint in configuration order."""
    return [{"name": j.name, "type": j.type, "q_offset": j.q_offset, "nq": j.nq, "nv": j.nv}
            for j in space.joints]


def _fl(a) -> list[float]:
    return [float(x) for x in np.asarray(a).reshape(-1)]


def path_document(space: ConfigurationSpace, problem_name: str, result: PlanningResult | None,
                  path: GeoPath | None, q_init, q_goals: Sequence, sample_step: float = 0.01,
                  seed: int | None = None, problem_file: str | None = None,
                  extra_stats: dict | None = None, roadmap: bool = False,
                  labels: Sequence[dict] | None = None,
                  segment_paths: Sequence[GeoPath] | None = None) -> dict[str, Any]:
    """Build the path file document (see the module docstring).

    ``segment_paths`` and ``labels``: for manipulation paths, the path of each segment (a
    path vector of straight pieces, whose ends all become waypoints) and one dict per
    segment (``transition``, ``state``, ``reversed``); ``path`` is then their concatenation.
    """
    if segment_paths is not None:
        if labels is None or len(labels) != len(segment_paths):
            raise ValueError("segment_paths needs one label per segment")
        path = PathVector(space, list(segment_paths)) if segment_paths else None
    if not sample_step > 0:
        raise ValueError(f"sample step must be positive, got {sample_step}")
    doc: dict[str, Any] = {
        "schema": PATH_SCHEMA, "problem": problem_name, "problem_file": problem_file,
        "solved": path is not None, "seed": seed, "layout": layout_of(space),
        "q_init": _fl(q_init), "q_goals": [_fl(g) for g in q_goals],
    }
    waypoints, segments, ts, qs = [], [], [], []
    states = []
    if path is not None:
        top = list(segment_paths) if segment_paths is not None else (
            path.paths if isinstance(path, PathVector) else [path])
        t = 0.0
        waypoints.append(_fl(top[0].initial))
        for i, p in enumerate(top):
            sub = p.paths if isinstance(p, PathVector) else [p]
            w0 = len(waypoints) - 1
            for piece in sub:
                waypoints.append(_fl(piece.end))
            seg: dict[str, Any] = {"t0": t, "t1": t + p.length}
            if labels is not None:
                seg.update(labels[i])
                seg["waypoints"] = [w0, len(waypoints) - 1]
            segments.append(seg)
            t += p.length
        tt, qq = path.sample(sample_step)
        ts, qs = _fl(tt), [_fl(q) for q in qq]
        if labels is not None:
            ends = np.array([s["t1"] for s in segments])
            for x in tt:
                k = min(int(np.searchsorted(ends, x, side="left")), len(segments) - 1)
                states.append(segments[k].get("state"))
    doc["waypoints"] = waypoints
    doc["segments"] = segments
    doc["length"] = float(path.length) if path is not None else None
    doc["samples"] = {"step": float(sample_step), "t": ts, "q": qs}
    if labels is not None:
        doc["samples"]["states"] = states
    stats: dict[str, Any] = {}
    if result is not None:
        s = result.stats
        stats = {"status": result.status.value, "wall_time_s": s.wall_time_s,
                 "cpu_time_s": s.cpu_time_s, "iterations": s.iterations, "nodes": s.nodes,
                 "collision_checks": s.collision_checks, "components": s.components}
        if s.goals_sampled:
            stats["goals_sampled"] = s.goals_sampled
    if extra_stats:
        stats.update(extra_stats)
    doc["stats"] = stats
    if roadmap and result is not None:
        rm = result.roadmap
        doc["roadmap"] = {"nodes": [_fl(q) for q in rm.configurations],
                          "edges": [[e.start, e.end] for e in rm.edges]}
    return doc


def write_path_file(doc: dict[str, Any], path: str | Path) -> None:
    """Write a path file atomically."""
    write_text_atomic(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")


def read_path_file(path: str | Path) -> dict[str, Any]:
    """Read and check a path file: its structure, types and sizes (:class:`PathFile`), every
    error at once.

    Raises:
        PathFileError: missing file, invalid JSON, unknown schema, a missing key, a value
            of the wrong type, a non-finite number; each error names the file and the key.
    """
    p = Path(path)
    doc = load_json(read_text(p, "path file", PathFileError), p, PathFileError)
    return checked_path_document(doc, p)


def checked_path_document(doc: Any, source: str | Path | None = None) -> dict[str, Any]:
    """``doc`` checked as a path file document (:class:`PathFile`), returned as it is.

    Raises:
        PathFileError: every error of the document, each naming the file and the key.
    """
    from foliation.problems.pathfile_schema import PathFile

    check_document(PathFile, doc, source, PathFileError)
    return doc


def path_from_document(space: ConfigurationSpace, doc: dict[str, Any], source: str = "path file"
                       ) -> PathVector:
    """The path of a path file: straight segments between consecutive waypoints.

    Raises:
        PathFileError: the layout does not match the space, or a waypoint is malformed.
    """
    layout = layout_of(space)
    if doc["layout"] != layout:
        names = [j["name"] for j in doc["layout"]]
        raise PathFileError(f"the file's layout ({names}) does not match the problem's "
                            f"({[j['name'] for j in layout]})", file=source, key_path=("layout",))
    wps = doc["waypoints"]
    if len(wps) < 2:
        raise PathFileError(f"a solved path needs at least 2 waypoints, got {len(wps)}", file=source,
                            key_path=("waypoints",))
    qs = []
    for i, w in enumerate(wps):
        try:
            qs.append(space.check(w, "waypoint"))
        except FoliationError as exc:
            raise PathFileError(str(exc), file=source, key_path=("waypoints", i)) from None
    return PathVector(space, [StraightPath(space, a, b) for a, b in itertools.pairwise(qs)])


def segment_pieces(doc: dict[str, Any], path: PathVector, source: str = "path file"
                   ) -> list[tuple[dict, list]]:
    """Group the straight pieces of ``path`` by the file's segments.

    Manipulation path files give each segment its waypoint range (``waypoints: [i0, i1]``);
    otherwise each segment is one piece.
    """
    pieces = path.paths
    out = []
    segs = doc["segments"]
    if all("waypoints" in s for s in segs):
        expected = 0
        for i, s in enumerate(segs):
            i0, i1 = s["waypoints"]  # two integers >= 0 (PathFile)
            if i0 != expected or not i0 < i1 <= len(pieces):
                raise PathFileError(f"waypoint range {[i0, i1]} does not continue the previous segment "
                                    f"(expected [{expected}, ...] within {len(pieces)} intervals)",
                                    file=source, key_path=("segments", i, "waypoints"))
            out.append((s, pieces[i0:i1]))
            expected = i1
        if expected != len(pieces):
            raise PathFileError(f"the segments cover {expected} of {len(pieces)} waypoint intervals",
                                file=source, key_path=("segments",))
        return out
    if len(segs) != len(pieces):
        raise PathFileError(f"{len(segs)} segments listed for {len(pieces)} waypoint intervals",
                            file=source, key_path=("segments",))
    return [(s, [p]) for s, p in zip(segs, pieces, strict=True)]
