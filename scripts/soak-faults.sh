#!/usr/bin/env bash
# Seeded soak of the session under injected faults (bench/soak_faults.cpp):
# hundreds of short simulated sessions, every third interrupted after its
# first record and resumed; prints sessions completed, records lost, poses
# recorded twice, unsafe commands (independent monitor), faults injected and
# reported. Exit 1 if records were lost or duplicated, a command was unsafe or
# a session did not complete.
#
# usage: scripts/soak-faults.sh [BUILD] [SESSIONS] [SEED]     (defaults: build 200 1)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
sessions=${2:-200}
seed=${3:-1}
cmake --build "$build" --target soak_faults -j"${JOBS:-2}" >/dev/null
exec nice -n 10 "$build/bench/soak_faults" --sessions "$sessions" --seed "$seed" --poses-per-target 1 --interrupt-every 3 \
  --dir "${TMPDIR:-/tmp}/pointcal-soak-$$"
