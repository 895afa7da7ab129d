"""Paths in the configuration space.

A path maps a parameter ``t`` in ``[0, length]`` to a configuration. For a straight path
``length`` is the weighted distance between its ends (see
:class:`foliation.configuration.ConfigurationSpace`), so the parameter measures, roughly,
how far the robot's bodies have travelled, in metres.
"""

from __future__ import annotations

import abc
import bisect
from collections.abc import Sequence

import numpy as np

from foliation.configuration.space import ConfigurationSpace

__all__ = ["Path", "StraightPath", "PathVector"]


class Path(abc.ABC):
    """A continuous map from ``[0, length]`` to configurations."""

    space: ConfigurationSpace

    @property
    @abc.abstractmethod
    def length(self) -> float:
        """Length of the parameter interval."""

    @abc.abstractmethod
    def _eval(self, t: float) -> np.ndarray:
        """Configuration at ``t`` in ``[0, length]`` (no checks)."""

    @abc.abstractmethod
    def extract(self, t0: float, t1: float) -> Path:
        """The sub-path from ``t0`` to ``t1`` (reversed when ``t1 < t0``)."""

    def __call__(self, t: float) -> np.ndarray:
        """Configuration at parameter ``t``, clipped to ``[0, length]``."""
        return self._eval(min(max(float(t), 0.0), self.length))

    @property
    def initial(self) -> np.ndarray:
        return self._eval(0.0)

    @property
    def end(self) -> np.ndarray:
        return self._eval(self.length)

    def reversed(self) -> Path:
        """The same path travelled backwards."""
        return self.extract(self.length, 0.0)

    def sample(self, step: float) -> tuple[np.ndarray, np.ndarray]:
        """Configurations every ``step`` of parameter, first and last included.

        Returns:
            ``(t, q)``: parameters, shape ``(n,)``, and configurations, shape ``(n, nq)``.
        """
        if not step > 0:
            raise ValueError(f"sample step must be positive, got {step}")
        n = max(int(np.ceil(self.length / step - 1e-9)), 1)
        t = np.linspace(0.0, self.length, n + 1) if self.length > 0 else np.zeros(1)
        return t, np.array([self._eval(x) for x in t])


class StraightPath(Path):
    """The geodesic of the configuration space between two configurations.

    ``q(t) = interpolate(q0, q1, t / length)`` with ``length = distance(q0, q1)``.
    """

    __slots__ = ("_length", "q0", "q1", "space")

    def __init__(self, space: ConfigurationSpace, q0: np.ndarray, q1: np.ndarray,
                 length: float | None = None):
        self.space = space
        self.q0 = np.array(q0, dtype=float)
        self.q1 = np.array(q1, dtype=float)
        self._length = space.distance(self.q0, self.q1) if length is None else float(length)

    @property
    def length(self) -> float:
        return self._length

    def _eval(self, t: float) -> np.ndarray:
        if self._length == 0.0:
            return self.q0.copy()
        return self.space.interpolate(self.q0, self.q1, t / self._length)

    def extract(self, t0: float, t1: float) -> StraightPath:
        a, b = self(t0), self(t1)
        return StraightPath(self.space, a, b, abs(t1 - t0) if self._length > 0 else 0.0)

    def __repr__(self) -> str:
        return f"StraightPath(length={self._length:.4g})"


class PathVector(Path):
    """Concatenation of paths; the parameter runs through them one after the other.

    Consecutive paths are expected to meet (the end of one is the start of the next);
    :meth:`append` does not check it, :func:`foliation.validation` does.
    """

    def __init__(self, space: ConfigurationSpace, paths: Sequence[Path] = ()):
        self.space = space
        self._paths: list[Path] = []
        self._ends: list[float] = []
        for p in paths:
            self.append(p)

    def append(self, path: Path) -> None:
        """Add a path at the end (a :class:`PathVector` is flattened)."""
        if isinstance(path, PathVector):
            for p in path.paths:
                self.append(p)
            return
        self._paths.append(path)
        self._ends.append((self._ends[-1] if self._ends else 0.0) + path.length)

    @property
    def paths(self) -> list[Path]:
        """The concatenated paths (a copy of the list)."""
        return list(self._paths)

    def __len__(self) -> int:
        return len(self._paths)

    @property
    def length(self) -> float:
        return self._ends[-1] if self._ends else 0.0

    def segment_bounds(self) -> list[tuple[float, float]]:
        """``(t0, t1)`` of each concatenated path."""
        starts = [0.0, *self._ends[:-1]]
        return list(zip(starts, self._ends, strict=False))  # an empty vector: no bounds

    def _locate(self, t: float) -> tuple[int, float]:
        i = bisect.bisect_left(self._ends, t)  # the ends are a Python list: no array made
        i = min(i, len(self._paths) - 1)
        start = self._ends[i - 1] if i > 0 else 0.0
        return i, t - start

    def _eval(self, t: float) -> np.ndarray:
        if not self._paths:
            raise ValueError("an empty path vector has no configuration")
        i, local = self._locate(t)
        return self._paths[i](local)

    def extract(self, t0: float, t1: float) -> PathVector:
        if t1 < t0:
            fwd = self.extract(t1, t0)
            return PathVector(self.space, [p.reversed() for p in reversed(fwd.paths)])
        out = PathVector(self.space)
        start = 0.0
        for p, end in zip(self._paths, self._ends, strict=True):
            a, b = max(t0, start), min(t1, end)
            if b > a or (not out._paths and a == b and start <= a <= end and t0 == t1):
                out.append(p.extract(a - start, b - start))
            start = end
        return out

    @property
    def initial(self) -> np.ndarray:
        return self._paths[0].initial

    @property
    def end(self) -> np.ndarray:
        return self._paths[-1].end

    def __repr__(self) -> str:
        return f"PathVector({len(self._paths)} paths, length={self.length:.4g})"
