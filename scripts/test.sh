#!/usr/bin/env bash
# Runs every test: builds Release and ASan+UBSan, and runs the whole ctest suite in each
# (unit, property, CLI and integration tests). This is the README's test command and what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
if [ -f tests/lsan.supp ]; then export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp}; fi
status=0
for kind in release asan; do
  echo "== $kind: build"
  bash scripts/build.sh "$kind"
  echo "== $kind: test"
  if ! ctest --test-dir "build/$kind" --output-on-failure -j "${TERRAIN_JOBS:-$(nproc)}"; then status=1; fi
done
exit $status
