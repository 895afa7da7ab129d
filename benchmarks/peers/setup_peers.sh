#!/usr/bin/env bash
# Create (once) the virtual environments of the peer planners, outside the repository.
#
#   bash benchmarks/peers/setup_peers.sh      # idempotent; prints "NAME PYTHON" per venv
#
# roboplan: FOLIATION_PEERS_VENV (default ~/.cache/foliation/peers-venv), roboplan 0.5.0
#   from PyPI with its own pinocchio; never imports foliation.
# OMPL:     FOLIATION_OMPL_VENV (default ~/.cache/foliation/ompl-venv), ompl 2.0.1 from PyPI
#   in a venv made with --system-site-packages from FOLIATION_PEERS_BASE_PYTHON (default
#   python3, the Python that runs foliation), so that the OMPL worker plans on the very
#   pinocchio/coal model foliation's loader builds (foliation itself comes from the
#   PYTHONPATH bench_peers.py passes). Nothing is installed into that base Python.
# VAMP:     `vamp-planner` has no wheel for this platform on PyPI; its source release (0.6.4)
#   downloads CPM.cmake and its C++ dependencies from GitHub while it builds (and needs
#   Eigen3), which fails without that access: it is not installed (README, Peers).
#
# Peers are never dependencies of foliation: nothing in src/ or tests/ imports them.
set -euo pipefail

REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BASE_PYTHON="${FOLIATION_PEERS_BASE_PYTHON:-python3}"
ROBOPLAN_VENV="${FOLIATION_PEERS_VENV:-$HOME/.cache/foliation/peers-venv}"
OMPL_VENV="${FOLIATION_OMPL_VENV:-$HOME/.cache/foliation/ompl-venv}"

outside_repo() {
  case "$(realpath -m "$1")/" in
    "$REPO_ROOT"/*) echo "setup_peers.sh: refusing to create a venv inside the repo: $1" >&2; exit 2;;
  esac
}

check_roboplan() {
  [ -x "$ROBOPLAN_VENV/bin/python" ] || return 1
  "$ROBOPLAN_VENV/bin/python" - <<'PYEOF' >/dev/null 2>&1
import importlib.metadata as m
assert m.version("roboplan") == "0.5.0", m.version("roboplan")
import os
import numpy, roboplan.core, roboplan.rrt  # noqa: F401
os._exit(0)  # roboplan 0.5.0 can crash at interpreter exit
PYEOF
}

check_ompl() {
  [ -x "$OMPL_VENV/bin/python" ] || return 1
  PYTHONPATH="$REPO_ROOT/src" "$OMPL_VENV/bin/python" - <<'PYEOF' >/dev/null 2>&1
import importlib.metadata as m
assert m.version("ompl") == "2.0.1", m.version("ompl")
import os
from ompl import base, geometric  # noqa: F401
import coal, pinocchio  # noqa: F401
import foliation.problems  # noqa: F401
os._exit(0)
PYEOF
}

make_venv() {  # make_venv DIR [--system-site-packages]
  outside_repo "$1"
  if [ ! -x "$1/bin/python" ]; then
    echo "setup_peers.sh: creating venv at $1" >&2
    mkdir -p "$(dirname "$1")"
    "$BASE_PYTHON" -m venv "${@:2}" "$1"
  fi
}

if check_roboplan; then
  echo "setup_peers.sh: roboplan venv already set up at $ROBOPLAN_VENV" >&2
else
  make_venv "$ROBOPLAN_VENV"
  "$ROBOPLAN_VENV/bin/python" -m pip install --quiet "roboplan==0.5.0" numpy >&2
  check_roboplan || { echo "setup_peers.sh: 'import roboplan' fails in $ROBOPLAN_VENV" >&2; exit 1; }
fi

if check_ompl; then
  echo "setup_peers.sh: OMPL venv already set up at $OMPL_VENV" >&2
else
  make_venv "$OMPL_VENV" --system-site-packages
  "$OMPL_VENV/bin/python" -m pip install --quiet "ompl==2.0.1" >&2
  check_ompl || { echo "setup_peers.sh: 'import ompl' (or foliation, pinocchio) fails in $OMPL_VENV" >&2; exit 1; }
fi

echo "roboplan $ROBOPLAN_VENV/bin/python"
echo "ompl $OMPL_VENV/bin/python"
