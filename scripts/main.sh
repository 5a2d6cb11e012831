#!/usr/bin/env bash
# Sets up and runs the main job: fly the paper's maneuver set and the circle with the PID,
# the bang-bang MPC and the compensated bang-bang MPC (Table 3, figures in out/), then the
# paper's Table 1 against minimum-snap and CasADi minimum-time references.
# Usage: bash scripts/main.sh [extra `bbmpc compare` options]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${BBMPC_VENV:-.venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
# shellcheck disable=SC1091
. "$VENV/bin/activate"
python -m pip install -q --upgrade pip
python -m pip install -q ".[reference]"
bbmpc compare --out out "$@"
echo
bbmpc table1 --plot out/table1.png
