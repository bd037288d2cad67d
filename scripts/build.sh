#!/usr/bin/env bash
# Configures and builds terrain-lod. Usage: scripts/build.sh [release|asan]  (default release)
# release -> build/release, asan -> build/asan (AddressSanitizer + UndefinedBehaviorSanitizer).
set -euo pipefail
cd "$(dirname "$0")/.."
kind=${1:-release}
case "$kind" in
  release) flags=(-DCMAKE_BUILD_TYPE=Release) ;;
  asan) flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DTERRAIN_SANITIZE=ON -DTERRAIN_BENCH=OFF) ;;
  *) echo "usage: scripts/build.sh [release|asan]" >&2; exit 2 ;;
esac
# The viewer's CesiumJS and the browser test's playwright-core (npm ci as this user; skipped when
# up to date). Without them the API still builds and runs; the browser test fails and says why.
bash scripts/viewer-deps.sh || echo "warning: viewer npm packages not installed (scripts/viewer-deps.sh failed)" >&2
jobs=${TERRAIN_JOBS:-$(nproc)}
# ccache hits across checkouts in other folders (CI clones), debug builds included.
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
cmake -S . -B "build/$kind" -G Ninja "${flags[@]}" >/dev/null
cmake --build "build/$kind" -j "$jobs"
