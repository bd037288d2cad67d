#!/usr/bin/env bash
# Installs what terrain-lod needs on Debian 12 (bookworm).
#   scripts/install-deps.sh          everything to build, test and run (used by .ci/run, the README
#                                    and the build stage of docker/Dockerfile)
#   scripts/install-deps.sh runtime  only the shared libraries the built binary loads (the slim
#                                    runtime stage of docker/Dockerfile)
# One list, one script, so that what CI proves is what the image does. Idempotent; needs root or sudo.
set -euo pipefail
mode=${1:-all}
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive

BUILD_PKGS=(
  build-essential cmake ninja-build ccache pkg-config git
  libcgal-dev libeigen3-dev libgmp-dev libmpfr-dev
  libpcl-dev
  libgdal-dev gdal-bin libproj-dev proj-data proj-bin
  libgeographiclib-dev
  libcpp-httplib-dev nlohmann-json3-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 curl ca-certificates
)
# Driven from outside the binary by the tests and the walkthrough: wrk for load, Debian's chromium
# for the viewer's browser test (playwright-core drives it; it never downloads a browser), clang with
# its runtime for the libFuzzer targets, valgrind for memcheck of the integration path.
TEST_PKGS=( wrk chromium clang libclang-rt-14-dev valgrind )
RUNTIME_PKGS=(
  libpcl-common1.13 libpcl-io1.13 libpcl-filters1.13 libpcl-kdtree1.13 libpcl-search1.13
  libgdal32 libproj25 proj-data libgeographiclib23 libcpp-httplib0.11
  libgmp10 libmpfr6 zlib1g curl ca-certificates
)

case "$mode" in
  all) pkgs=("${BUILD_PKGS[@]}" "${TEST_PKGS[@]}") ;;
  runtime) pkgs=("${RUNTIME_PKGS[@]}") ;;
  *) echo "usage: scripts/install-deps.sh [all|runtime]" >&2; exit 2 ;;
esac

$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null
# The viewer's CesiumJS and the browser test's playwright-core come from the npm registry
# (installed as the user by the build, not here); use the machine's Node.js if it has one, else Debian's.
if [ "$mode" = all ] && ! command -v npm >/dev/null; then
  $SUDO apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
fi
echo "install-deps ($mode): done"
