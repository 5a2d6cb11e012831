#!/usr/bin/env bash
# Sets up and runs the main job: fly the paper's maneuver set and the circle with the PID,
# the bang-bang MPC and the compensated bang-bang MPC (Table 3, figures in out/), then the
# paper's Table 1 against minimum-snap and CasADi minimum-time references, then a race
# through the circle's gates (bbmpc race).
# Usage: bash scripts/main.sh [extra `bbmpc compare` options]
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_venv.sh "[reference]"
bbmpc compare --out out "$@"
echo
bbmpc table1 --plot out/table1.png
echo
# Racing through the gates of the paper's circle: look-ahead vs greedy bang-bang, a PID tuned
# for the track, and the minimum-time lap (~30 s, most of it the PID's tuning).
bbmpc race --track circle --plot out/race-circle.png
