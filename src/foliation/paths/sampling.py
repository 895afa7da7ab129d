"""Where constraints are verified along piecewise-straight paths.

A projected path is the straight pieces between its projected points; the constraints
hold at those points (within the solver's ``error_threshold``) and are *verified* along
every piece at points no more than :data:`SAMPLE_SPACING` apart, both in path parameter
and in every tangent coordinate (rad or m), with tolerance :data:`CONSTRAINT_TOLERANCE`.
Path projectors (:mod:`foliation.paths.projectors`) refine a piece where a sample misses
the tolerance, and ``foliation check`` applies the same rule to the waypoints of a path
file; neither depends on a spacing that a user, a problem file or a path file chooses.

What this proves: at every sample the worst residual is at most
:data:`CONSTRAINT_TOLERANCE`. Between two samples ``h`` apart in the max-norm of the tangent
coordinates, a residual whose Lipschitz constant (in that norm) is ``L`` exceeds it by at
most ``L h / 2 <= L * SAMPLE_SPACING / 2``: for a relative pose carried by a kinematic
chain, ``L`` is at most the sum over the chain's joints of ``max(1, reach)`` (1 rad of
rotation per radian, ``reach`` metres of translation per radian).
"""

from __future__ import annotations

import math

import numpy as np

from foliation.configuration.space import ConfigurationSpace

__all__ = ["SAMPLE_SPACING", "CONSTRAINT_TOLERANCE", "straight_fractions"]

SAMPLE_SPACING = 0.01
"""Largest gap between consecutive verification samples, in path parameter and in every
tangent coordinate."""

CONSTRAINT_TOLERANCE = 1e-3
"""Worst residual allowed at a verification sample."""


def straight_fractions(space: ConfigurationSpace, q0: np.ndarray, q1: np.ndarray,
                       spacing: float = SAMPLE_SPACING) -> np.ndarray:
    """Fractions ``u`` in [0, 1] (both ends included) of the straight path ``q0 -> q1``
    whose points ``interpolate(q0, q1, u)`` are at most ``spacing`` apart in weighted
    distance and in every tangent coordinate."""
    dq = space.difference(q0, q1)
    span = max(float(np.abs(dq).max(initial=0.0)), space.distance(q0, q1))
    n = max(math.ceil(span / spacing - 1e-12), 1)
    return np.linspace(0.0, 1.0, n + 1)
