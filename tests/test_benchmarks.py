"""The benchmark runner itself works (one seed, tiny budget, without HPP)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parent.parent


def test_compare_runner_one_seed(tmp_path):
    env = dict(os.environ, FOLIATION_BENCH_RESULTS=str(tmp_path))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "compare.py"), "--no-hpp", "--quick",
                          "--seeds", "1", "--problems", "ur5-obstacles", "--out", "t"],
                         capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads((tmp_path / "t.json").read_text())
    rows = data["rows"]
    assert len(rows) == 4 and all(r["problem"] == "ur5-obstacles" for r in rows)
    assert all(r["ours"]["runs"] == 1 and r["hpp"] is None for r in rows)
    assert all(r["our_runs"][0]["solved"] for r in rows)
    table = (tmp_path / "t.md").read_text()
    assert "| ur5-obstacles | birrt | dichotomy | certified |" in table
