#!/usr/bin/env bash
# Create (once) a virtual environment holding HPP 9.0.2 from PyPI, outside the repository.
# Usage: bash benchmarks/hpp/setup_hpp.sh    -> prints the venv's python path on its last line.
# The venv location can be changed with FOLIATION_HPP_VENV. Never touches the main Python.
set -euo pipefail

VENV="${FOLIATION_HPP_VENV:-$HOME/.cache/foliation/hpp-venv}"
BASE_PYTHON="${FOLIATION_HPP_BASE_PYTHON:-python3}"
PACKAGES=(hpp-manipulation==9.0.2 hpp-python==9.0.2 example-robot-data numpy)

# Refuse to put the venv inside the repository (it is hundreds of MB of binaries).
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
case "$(realpath -m "$VENV")/" in
  "$REPO_ROOT"/*) echo "setup_hpp.sh: refusing to create the venv inside the repo: $VENV" >&2; exit 2;;
esac

PY="$VENV/bin/python"
check() {
  # True when the venv exists and pyhpp imports with the right versions.
  [ -x "$PY" ] || return 1
  local lib
  lib="$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix/lib"
  LD_LIBRARY_PATH="$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$PY" - <<'PYEOF' >/dev/null 2>&1
import importlib.metadata as m
assert m.version("hpp-manipulation") == "9.0.2", m.version("hpp-manipulation")
assert m.version("hpp-python") == "9.0.2", m.version("hpp-python")
m.version("example-robot-data")
import numpy, pyhpp.core, pyhpp.manipulation  # noqa: F401
PYEOF
}

if check; then
  echo "setup_hpp.sh: HPP venv already set up at $VENV" >&2
else
  if [ ! -x "$PY" ]; then
    echo "setup_hpp.sh: creating venv at $VENV" >&2
    mkdir -p "$(dirname "$VENV")"
    "$BASE_PYTHON" -m venv "$VENV"
  fi
  # Install with the venv's own pip only: the main environment is never touched.
  "$PY" -m pip install --quiet --upgrade pip >&2
  "$PY" -m pip install --quiet "${PACKAGES[@]}" >&2
  if ! check; then
    echo "setup_hpp.sh: installed, but 'import pyhpp' still fails in $VENV" >&2
    exit 1
  fi
fi
echo "$PY"
