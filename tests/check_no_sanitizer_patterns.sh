#!/usr/bin/env bash
# Each pattern of tests/CMakeLists.txt's no_sanitizer_tests names at least
# one test of the executables given: a test renamed would otherwise go back
# into the sanitizer pass unnoticed (ctest: NoSanitizerPatterns.EachNamesATest).
#   check_no_sanitizer_patterns.sh 'Pattern1:Pattern2:...' EXECUTABLE...
set -euo pipefail
patterns="$1"
shift
names=()
for exe in "$@"; do
  suite=""
  # --gtest_list_tests: "Suite." lines, then "  Test" lines (either may end in "  # ...").
  while IFS= read -r line; do
    case "$line" in
      "Running main() from"*) ;;
      "  "*) test="${line#  }"; names+=("$suite${test%%  #*}") ;;
      *) suite="${line%%  #*}" ;;
    esac
  done < <("$exe" --gtest_list_tests --gtest_filter="$patterns")
done
status=0
IFS=':' read -ra list <<< "$patterns"
for pattern in "${list[@]}"; do
  found=0
  for name in "${names[@]}"; do
    # shellcheck disable=SC2053  # the pattern is a glob on purpose, as GoogleTest's
    if [[ "$name" == $pattern ]]; then found=1; break; fi
  done
  if (( !found )); then
    echo "no test matches the no_sanitizer pattern '$pattern' (tests/CMakeLists.txt, no_sanitizer_tests): renamed or removed?"
    status=1
  fi
done
echo "${#names[@]} tests skipped by the sanitizer pass, matched by ${#list[@]} patterns"
exit "$status"
