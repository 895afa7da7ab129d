"""The line protocol between ``bench_peers.py`` and its warm worker processes.

Standard library only: each worker runs in its own virtual environment (``setup_peers.sh``).
The driver writes one JSON request per line on the worker's standard input; the worker
answers each with one JSON line on the file descriptor that was its standard output when
it started. Everything else the worker or its libraries print (OMPL's log lines, C++
``std::cout``) goes to standard error: :func:`serve` points file descriptor 1 there first.

Requests: ``{"cmd": "load", "scene": KEY, ...}`` (prepare a scene), ``{"cmd": "plan",
"scene": KEY, "seed": S, "budget": B}`` (plan once; the answer has ``solved``, ``cpu_s``,
``wall_s`` around the planner's call only and ``waypoints``), ``{"cmd": "collisions",
"scene": KEY, "qs": [...]}`` (whether each configuration collides), ``{"cmd":
"time_checks", "scene": KEY, "qs": [...], "repeats": R}`` (CPU and wall microseconds of
one collision check, medians over the repetitions), ``{"cmd": "quit"}``. A failed request
answers ``{"error": MESSAGE}``.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
import traceback


def serve(handlers: dict) -> None:
    """Answer requests from standard input with ``handlers[cmd](request)`` until ``quit``."""
    out = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # whatever else is printed goes to stderr
    sys.stdout = sys.stderr
    for line in sys.stdin:
        if not line.strip():
            continue
        req = json.loads(line)
        if req["cmd"] == "quit":
            break
        try:
            ans = handlers[req["cmd"]](req)
        except Exception as exc:  # reported to the driver, which decides
            traceback.print_exc()
            ans = {"error": f"{type(exc).__name__}: {exc}"}
        out.write(json.dumps(ans) + "\n")
    out.flush()


def timed(fn):
    """``(value, cpu s, wall s)`` of ``fn()``."""
    c0, w0 = time.process_time(), time.perf_counter()
    value = fn()
    return value, time.process_time() - c0, time.perf_counter() - w0


def time_checks(check, qs, repeats: int) -> dict:
    """CPU and wall microseconds per ``check(q)`` over ``qs``, medians of ``repeats``
    passes."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        for q in qs:
            check(q)
        cpu.append((time.process_time() - c0) / len(qs) * 1e6)
        wall.append((time.perf_counter() - w0) / len(qs) * 1e6)
    return {"cpu_us": statistics.median(cpu), "wall_us": statistics.median(wall)}
