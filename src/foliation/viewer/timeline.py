"""What the viewer plays: configurations over a time axis, with per-segment labels.

A :class:`Timeline` comes from a foliation :class:`~foliation.paths.path.Path` (the axis is
the path parameter, evaluated exactly), from the ``samples`` of a path file (the axis is
the samples' ``t``; configurations between samples are interpolated on the manifold),
or from a :class:`~foliation.optimization.trajectory.Trajectory` (the axis is time in
seconds). Segment labels are read when present: ``segments[i].transition`` and
``segments[i].state`` of a path file, ``samples.states[k]`` per sample, a trajectory
segment's ``transition``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from foliation.configuration.space import ConfigurationSpace
from foliation.errors import PathFileError
from foliation.optimization.trajectory import Trajectory
from foliation.paths.path import Path, PathVector

__all__ = ["SegmentLabel", "Timeline", "format_time"]


def format_time(t: float, unit: str = "", digits: int = 2) -> str:
    """A time (or path parameter) as displayed: ``digits`` decimals and the unit.

    >>> format_time(15.439979, "s")
    '15.44 s'
    >>> format_time(0.5)
    '0.50'
    """
    text = f"{float(t):.{digits}f}"
    if text.startswith("-") and float(text) == 0:
        text = text[1:]  # no "-0.00"
    return f"{text} {unit}" if unit else text


@dataclass(frozen=True)
class SegmentLabel:
    """One segment of a timeline: ``[t0, t1]`` and its labels (``None`` when absent)."""

    t0: float
    t1: float
    transition: str | None = None
    state: str | None = None


@dataclass(frozen=True, eq=False)
class Timeline:
    """Configurations along an axis ``[0, duration]``.

    Attributes:
        space: the configuration space.
        t: sample abscissae, shape ``(n,)``, increasing.
        q: configurations at ``t``, shape ``(n, nq)``.
        segments: segment intervals and labels.
        states: optional state label of each sample.
        unit: ``"s"`` for time, ``""`` for the path parameter.
        path: the path when built from one (then :meth:`at` evaluates it exactly).
    """

    space: ConfigurationSpace
    t: np.ndarray
    q: np.ndarray
    segments: tuple[SegmentLabel, ...] = ()
    states: tuple[str | None, ...] | None = None
    unit: str = ""
    path: Path | None = field(default=None, repr=False)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    # -- constructors ---------------------------------------------------------------------
    @classmethod
    def from_path(cls, space: ConfigurationSpace, path: Path, step: float = 0.01) -> Timeline:
        """Along the path parameter; sampled every ``step`` for the trace only."""
        t, q = path.sample(step)
        bounds = path.segment_bounds() if isinstance(path, PathVector) else [(0.0, path.length)]
        return cls(space, t, q, tuple(SegmentLabel(a, b) for a, b in bounds), path=path)

    @classmethod
    def from_trajectory(cls, space: ConfigurationSpace, traj: Trajectory) -> Timeline:
        """Along time (s)."""
        _check_layout(space, traj.layout, "trajectory")
        segs = tuple(SegmentLabel(g.t0, g.t1, g.transition) for g in traj.segments)
        return cls(space, np.asarray(traj.t, float), np.asarray(traj.q, float), segs, unit="s")

    @classmethod
    def from_samples(cls, space: ConfigurationSpace, t: Sequence[float], q: Sequence[Sequence[float]],
                     segments: Sequence[Mapping[str, Any]] = (), states: Sequence[str | None] | None = None
                     ) -> Timeline:
        """From samples ``t`` (n,), ``q`` (n, nq) and optional path-file style segments."""
        tt = np.asarray(t, dtype=float).reshape(-1)
        qq = np.asarray(q, dtype=float)
        if tt.size == 0:
            raise PathFileError("there are no samples to play")
        if qq.shape != (tt.size, space.nq):
            raise PathFileError(f"samples: expected q of shape ({tt.size}, {space.nq}), got {qq.shape}")
        if np.any(np.diff(tt) < 0):
            raise PathFileError("samples: t must be non-decreasing")
        if states is not None and len(states) != tt.size:
            raise PathFileError(f"samples: {len(states)} states for {tt.size} samples")
        segs = tuple(SegmentLabel(float(g["t0"]), float(g["t1"]), g.get("transition"), g.get("state"))
                     for g in segments)
        return cls(space, tt, qq, segs, None if states is None else tuple(states))

    @classmethod
    def from_document(cls, space: ConfigurationSpace, doc: Mapping[str, Any]) -> Timeline:
        """From a path file document (its ``samples``, ``segments``, ``samples.states``)."""
        _check_layout(space, doc.get("layout"), "path file")
        s = doc.get("samples") or {}
        return cls.from_samples(space, s.get("t", []), s.get("q", []), doc.get("segments") or (),
                                s.get("states"))

    @classmethod
    def make(cls, space: ConfigurationSpace, item: Any, step: float = 0.01) -> Timeline:
        """From a Path, Trajectory, Timeline, path file document or ``(t, q)`` pair."""
        if isinstance(item, Timeline):
            return item
        if isinstance(item, Path):
            return cls.from_path(space, item, step)
        if isinstance(item, Trajectory):
            return cls.from_trajectory(space, item)
        if isinstance(item, Mapping):
            if "samples" in item:
                return cls.from_document(space, item)
            return cls.from_samples(space, item["t"], item["q"], item.get("segments") or (),
                                    item.get("states"))
        if isinstance(item, tuple) and len(item) == 2:
            return cls.from_samples(space, item[0], item[1])
        raise TypeError("play() takes a foliation Path, a Trajectory, a path file document, "
                        f"samples {{'t', 'q'}} or a (t, q) pair; got {type(item).__name__}")

    # -- evaluation -----------------------------------------------------------------------
    def at(self, t: float) -> np.ndarray:
        """Configuration at ``t`` (clipped to ``[0, duration]``), shape ``(nq,)``."""
        t = min(max(float(t), float(self.t[0])), self.duration)
        if self.path is not None:
            return self.path(t)
        k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1))
        if k >= len(self.t) - 1 or self.t[k + 1] <= self.t[k]:
            return self.q[k].copy()
        u = (t - self.t[k]) / (self.t[k + 1] - self.t[k])
        return self.space.interpolate(self.q[k], self.q[k + 1], u)

    def segment_index(self, t: float) -> int | None:
        """Index of the segment containing ``t`` (the later one at a boundary)."""
        if not self.segments:
            return None
        for i, g in enumerate(self.segments):
            if t < g.t1 or i == len(self.segments) - 1:
                return i
        return None

    def state_at(self, t: float) -> str | None:
        """State label of the sample nearest ``t``, if samples carry states."""
        if self.states is None:
            return None
        k = int(np.argmin(np.abs(self.t - t)))
        return self.states[k]

    def describe(self, t: float) -> str:
        """A one-line description (markdown) of where ``t`` is: segment, transition, state."""
        parts = [f"**t** = {format_time(t, self.unit)} / {format_time(self.duration, self.unit)}"]
        i = self.segment_index(t)
        if i is not None:
            g = self.segments[i]
            parts.append(f"**segment** {i + 1} / {len(self.segments)}")
            if g.transition:
                parts.append(f"**transition** {g.transition}")
            if g.state:
                parts.append(f"**state** {g.state}")
        st = self.state_at(t)
        if st and (i is None or self.segments[i].state != st):
            parts.append(f"**state** {st}")
        return "  \n".join(parts)


def _check_layout(space: ConfigurationSpace, layout, what: str) -> None:
    if layout is None:
        return
    names = [j.get("name") for j in layout]
    if names != space.joint_names:
        raise PathFileError(f"the {what}'s joints ({names}) do not match the problem's "
                            f"({space.joint_names})")
