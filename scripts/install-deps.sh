#!/usr/bin/env bash
# Installs everything terrain-lod needs to build, test and run on Debian 12 (bookworm).
# Used by .ci/run, by the README's set-up command and by docker/Dockerfile, so that what CI proves
# is what the image does. Idempotent; needs root (or sudo).
set -euo pipefail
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

# Only what the tests and the walkthrough drive from outside the binary.
TEST_PKGS=( wrk )

$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${BUILD_PKGS[@]}" "${TEST_PKGS[@]}" >/dev/null
echo "install-deps: done"
