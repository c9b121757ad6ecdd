#!/usr/bin/env bash
# Compiler and linker launcher for scripts/build-profile.sh: runs the command
# and appends "user_s sys_s wall_s output" to $POINTCAL_TIME_LOG (CPU times
# are what to compare on a shared machine; wall time varies with its load).
out=""
prev=""
for arg in "$@"; do
  [ "$prev" = "-o" ] && out="$arg"
  prev="$arg"
done
exec /usr/bin/time -a -o "${POINTCAL_TIME_LOG:-/dev/null}" -f "%U %S %e ${out:-?}" "$@"
