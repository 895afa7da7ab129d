"""Atomic file writes (see :mod:`foliation.fileio`)."""

from foliation.fileio import write_text_atomic

__all__ = ["write_text_atomic"]
