"""Straight paths on the Lie group and their concatenations."""

from foliation.paths.path import Path, PathVector, StraightPath

__all__ = ["Path", "StraightPath", "PathVector"]
