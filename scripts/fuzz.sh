#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, -DTERRAIN_FUZZ=ON, build/fuzz) and runs them.
#   scripts/fuzz.sh [SECONDS] [TARGET...]   fuzz each target SECONDS (default 60), one after the other
#   scripts/fuzz.sh --replay [TARGET...]    run every committed corpus and regression input once
#   scripts/fuzz.sh --merge [TARGET...]     minimise the working corpus into tests/fuzz/corpus/<target>
# Targets: las xyz mesh qmesh pm request (all by default).
# The working corpus grows in build/fuzz/work/<target> (seeded from tests/fuzz/corpus/<target>).
# A crash, leak, timeout (-timeout=10 s) or memory blow-up (-rss_limit_mb=2048) is copied to
# tests/fuzz/regressions/<target>/ so it is replayed by test_fuzz_replay from then on; fix the parser
# and commit the input with the fix. Exit status 1 when any target failed.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
all=(las xyz mesh qmesh pm request)
mode=fuzz seconds=60
case "${1:-}" in
  --replay) mode=replay; shift ;;
  --merge) mode=merge; shift ;;
  ''|*[!0-9]*) ;;
  *) seconds=$1; shift ;;
esac
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

build=build/fuzz
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTERRAIN_FUZZ=ON \
  -DTERRAIN_BENCH=OFF >/dev/null
cmake --build "$build" -j "${TERRAIN_JOBS:-$(nproc)}" --target $(printf 'fuzz_%s ' "${targets[@]}")

# Leaks are errors; a UBSan report aborts so libFuzzer keeps the input.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
for t in "${targets[@]}"; do
  bin=$build/tests/fuzz/fuzz_$t
  seeds=tests/fuzz/corpus/$t regressions=tests/fuzz/regressions/$t
  case $mode in
    replay)
      files=$(find "$seeds" "$regressions" -type f 2>/dev/null | sort || true)
      n=$(printf '%s\n' "$files" | grep -c . || true)
      if printf '%s\n' "$files" | xargs "$bin" -timeout=10 -rss_limit_mb=2048 >"$build/replay-$t.log" 2>&1; then
        echo "replay $t: $n inputs, ok"
      else
        echo "replay $t: FAILED ($build/replay-$t.log)"; tail -30 "$build/replay-$t.log"; status=1
      fi
      ;;
    merge)
      mkdir -p "$build/work/$t" "$build/merged/$t"
      rm -f "$build/merged/$t"/*
      "$bin" -merge=1 -timeout=10 -rss_limit_mb=2048 "$build/merged/$t" "$seeds" "$build/work/$t" >"$build/merge-$t.log" 2>&1
      # Keep the hand-made seeds under their names; add the fuzzer's minimised finds beside them,
      # named by their SHA-1 (libFuzzer's names), leaving out copies of a seed.
      find "$seeds" -type f ! -name 'valid-*' ! -name 'bad-*' ! -name 'truncated-*' -delete
      known=$(find "$seeds" -type f -exec sha1sum {} + | cut -c1-40)
      for f in "$build/merged/$t"/*; do
        h=$(basename "$f")
        grep -qx "$h" <<<"$known" || cp "$f" "$seeds/$h"
      done
      echo "merge $t: $(find "$seeds" -type f | wc -l) files, $(du -sk "$seeds" | cut -f1) KiB in $seeds"
      ;;
    fuzz)
      # Only this run's finds are copied below (an earlier run's artefacts are already kept or fixed).
      rm -rf "$build/crashes/$t"
      mkdir -p "$build/work/$t" "$build/crashes/$t"
      log=$build/fuzz-$t.log
      echo "== fuzz $t: ${seconds}s"
      set +e
      "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$root/$build/crashes/$t/" "$build/work/$t" "$seeds" >"$log" 2>&1
      rc=$?
      set -e
      runs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
      corp=$(find "$build/work/$t" -type f | wc -l)
      echo "fuzz $t: rc=$rc, $runs executions, working corpus $corp files"
      if [ $rc -ne 0 ]; then
        status=1
        grep -E 'ERROR|SUMMARY|runtime error|what\(\)' "$log" | head -5 || true
        mkdir -p "$regressions"
        for f in "$build/crashes/$t"/*; do
          [ -f "$f" ] || continue
          cp "$f" "$regressions/"
          echo "kept $regressions/$(basename "$f") (see $log)"
        done
      fi
      ;;
  esac
done
exit $status
