#!/usr/bin/env bash
# Sets up and runs the main job: fly the paper's maneuver set and the circle with the PID,
# the bang-bang MPC and the compensated bang-bang MPC (Table 3, figures in out/), then the
# paper's Table 1 against minimum-snap and CasADi minimum-time references.
# Usage: bash scripts/main.sh [extra `bbmpc compare` options]
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_venv.sh "[reference]"
bbmpc compare --out out "$@"
echo
bbmpc table1 --plot out/table1.png
