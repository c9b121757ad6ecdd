#!/usr/bin/env bash
# Runs the libFuzzer harnesses of tests/fuzz one after the other (one core:
# the machine may be shared), each for SECONDS, from a seed corpus made of
# tests/fuzz/corpus/<name>/ plus the samples and data/ files of its kind.
# The growing corpus stays in BUILD/fuzz-corpus/<name>; a crashing input is
# written to BUILD/fuzz-artifacts/ and ends the run with a non-zero status
# (copy it into tests/fuzz-regressions/<name>/ once fixed).
#
# usage: scripts/run-fuzzers.sh BUILD SECONDS [name...]   (names: dataset robot camera fixture laser detect)
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:?build directory}
seconds=${2:?seconds per harness}
shift 2
names=("$@")
[ ${#names[@]} -eq 0 ] && names=(dataset robot camera fixture laser detect)

seed_dir() {  # the seeds of one harness, gathered into BUILD/fuzz-seeds/<name>
  local name=$1 dir=$build/fuzz-seeds/$1
  rm -rf "$dir" && mkdir -p "$dir"
  [ -d tests/fuzz/corpus/$name ] && cp tests/fuzz/corpus/$name/* "$dir"/
  [ -d tests/fuzz-regressions/$name ] && cp tests/fuzz-regressions/$name/* "$dir"/ 2>/dev/null
  case $name in
    dataset) for d in datasets/samples/*/; do cp "$d/dataset.yaml" "$dir/$(basename "$d").yaml"; done ;;
    robot) cp data/robots/*.yaml "$dir"/ ;;
    fixture) cp data/fixtures/*.yaml "$dir"/ ;;
    detect) ;;  # only tests/fuzz/corpus/detect: small frames (a full-size frame takes ~1 s per run under ASan)
  esac
  echo "$dir"
}

status=0
mkdir -p "$build/fuzz-artifacts"
for name in "${names[@]}"; do
  bin=$build/tests/fuzz/fuzz_$name
  [ -x "$bin" ] || { echo "run-fuzzers: $bin not built" >&2; exit 2; }
  seeds=$(seed_dir "$name")
  corpus=$build/fuzz-corpus/$name
  mkdir -p "$corpus"
  echo "== fuzz_$name for ${seconds}s (seeds $(ls "$seeds" | wc -l), corpus $(ls "$corpus" | wc -l))"
  # One process, one core; 10 s per input counts as a hang; 2 GB as a leak/blow-up.
  if ! nice -n 10 "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$build/fuzz-artifacts/$name-" "$corpus" "$seeds" 2>"$build/fuzz-$name.log"; then
    echo "run-fuzzers: fuzz_$name found a problem (see $build/fuzz-$name.log and $build/fuzz-artifacts/)" >&2
    tail -40 "$build/fuzz-$name.log" >&2
    status=1
  fi
  grep -E "^stat::|Done [0-9]+ runs" "$build/fuzz-$name.log" | sed "s/^/  fuzz_$name: /"
done
exit $status
