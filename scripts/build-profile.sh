#!/usr/bin/env bash
# What the build spends its time on: configures BUILD_DIR (default
# build-profile) with every compile and link timed by scripts/time-command.sh
# (no ccache), builds what `make test` builds (TARGET, default
# pointcal_test_programs; TARGET=all for everything) with the Makefile's
# CMAKE_FLAGS (-O2 -g1; g++, gcc and lld unless CXX_COMPILER, C_COMPILER,
# LINKER say otherwise), and prints the CPU time per kind of step and the
# most expensive translation units and links.
#
#   [TARGET=...] scripts/build-profile.sh [BUILD_DIR] [JOBS] [-- extra cmake arguments]
#
# Compare CPU seconds (user + sys), not wall time, on a shared machine.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build-profile}"
jobs="${2:-2}"
shift $(( $# > 2 ? 2 : $# ))
[ "${1:-}" = "--" ] && shift
mkdir -p "$build"
build="$(cd "$build" && pwd)"
export POINTCAL_TIME_LOG="$build/time.log"
launcher="$root/scripts/time-command.sh"
# The Makefile's own CMAKE_FLAGS (CXX_COMPILER, C_COMPILER, LINKER from the
# environment reach them as make variables).
mapfile -t flags < <(make -s --no-print-directory -C "$root" print-cmake-flags)
cmake -S "$root" -B "$build" "${flags[@]}" \
  -DCMAKE_CXX_COMPILER_LAUNCHER="$launcher" -DCMAKE_C_COMPILER_LAUNCHER="$launcher" \
  -DCMAKE_CXX_LINKER_LAUNCHER="$launcher" -DCMAKE_C_LINKER_LAUNCHER="$launcher" "$@" >/dev/null
start=$(date +%s)
nice cmake --build "$build" -j"$jobs" --target "${TARGET:-pointcal_test_programs}"
echo "wall time of the build: $(( $(date +%s) - start )) s"
python3 "$root/scripts/build-profile-summary.py" "$POINTCAL_TIME_LOG" "$root"
