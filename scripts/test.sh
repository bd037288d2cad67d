#!/usr/bin/env bash
# Runs every test: builds Release and ASan+UBSan, and runs the whole ctest suite in each
# (unit, property, CLI and integration tests), then a fuzz smoke stage: every libFuzzer target of
# tests/fuzz for TERRAIN_FUZZ_SECONDS (default 30) each, after replaying the committed inputs.
# TERRAIN_FUZZ_SECONDS=0 skips the fuzz stage. This is the README's test command and what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
if [ -f tests/lsan.supp ]; then export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp}; fi
# The heap terrain-lod gives itself (terrain/mesh/huge_pages.h), for every binary the tests start:
# they then run as the image and the CLI do, and the CLI does not re-execute itself.
export GLIBC_TUNABLES=${GLIBC_TUNABLES:-glibc.malloc.hugetlb=1}
status=0
for kind in release asan; do
  echo "== $kind: build"
  bash scripts/build.sh "$kind"
  echo "== $kind: test"
  if ! ctest --test-dir "build/$kind" --output-on-failure -j "${TERRAIN_JOBS:-$(nproc)}"; then status=1; fi
done
fuzz_seconds=${TERRAIN_FUZZ_SECONDS:-30}
if [ "$fuzz_seconds" -gt 0 ]; then
  # The fuzz stage gets its own sanitizer options (scripts/fuzz.sh): libFuzzer keeps the input itself.
  echo "== fuzz: replay committed inputs, then ${fuzz_seconds}s per target"
  if ! env -u ASAN_OPTIONS -u UBSAN_OPTIONS bash scripts/fuzz.sh --replay; then status=1; fi
  if ! env -u ASAN_OPTIONS -u UBSAN_OPTIONS bash scripts/fuzz.sh "$fuzz_seconds"; then status=1; fi
fi
exit $status
