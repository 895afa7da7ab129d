"""The memory a run uses: its own peak, above what its process held when it started.

A run's process is forked from the campaign's forkserver, which has imported the library
(pinocchio, coal, numpy, foliation: ~150 MB resident, shared with every run). The
process's peak resident memory (``ru_maxrss``) counts that baseline in every run; what a
run needs is the peak above it. On Linux, :class:`PeakMemory` resets the process's
high-water mark (``/proc/self/clear_refs``, ``5``) and reads its resident set (``VmRSS``)
when it starts, and ``own_peak_mib`` is the high-water mark (``VmHWM``) since then less
that start: the most resident memory the run added at any time (its allocations, and the
pages of the preloaded library it touched for the first time). Elsewhere the same
difference of ``ru_maxrss``, which cannot see below the process's earlier peak.
"""

from __future__ import annotations

import contextlib
import resource
import sys

__all__ = ["PeakMemory", "resident_kib"]


def _status_kib(field: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def _maxrss_kib() -> int:
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r // 1024 if sys.platform == "darwin" else r  # bytes on macOS, KiB on Linux


def resident_kib() -> int:
    """The resident memory of this process now (KiB; its peak so far off Linux)."""
    v = _status_kib("VmRSS")
    return v if v is not None else _maxrss_kib()


class PeakMemory:
    """Peak resident memory of this process from now on, above its resident memory now
    (module docstring). Start it first thing in the run's process."""

    def __init__(self) -> None:
        with contextlib.suppress(OSError), open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")  # reset VmHWM to the current resident set
        self.start_kib = resident_kib()

    @property
    def start_mib(self) -> float:
        """The resident memory when it started (MiB)."""
        return self.start_kib / 1024.0

    def own_peak_mib(self) -> float:
        """The peak since it started, less the resident memory then (MiB, >= 0)."""
        peak = _status_kib("VmHWM")
        if peak is None:
            peak = _maxrss_kib()
        return max(peak - self.start_kib, 0) / 1024.0
