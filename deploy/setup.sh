#!/usr/bin/env bash
# Installs every Debian package fdp needs (idempotent), then configures and builds.
#   deploy/setup.sh [BUILD_DIR]      (default: build)
#   FDP_INSTALL_PREFIX=/opt/fdp deploy/setup.sh   also installs there (bin/, share/fdp/)
#   FDP_CMAKE_ARGS="-DFDP_SANITIZE=ON" deploy/setup.sh build-asan   more CMake arguments
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$here/build}

mapfile -t wanted < <(grep -vE '^\s*(#|$)' "$here/deploy/packages.txt")
missing=()
for p in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
# LibTorch must run on OpenBLAS, not the reference BLAS (5x slower).
blas=$(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3 || true)
case "$blas" in *openblas*) ;; *) echo "setup: warning: libblas.so.3 -> $blas is not OpenBLAS" >&2 ;; esac

jobs=${FDP_JOBS:-$(nproc)}
# shellcheck disable=SC2086  # FDP_CMAKE_ARGS is a list of arguments
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release ${FDP_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j "$jobs"
echo "setup: built in $build"
if [ -n "${FDP_INSTALL_PREFIX:-}" ]; then
  cmake --install "$build" --prefix "$FDP_INSTALL_PREFIX" > /dev/null
  echo "setup: installed in $FDP_INSTALL_PREFIX (programs in bin/, tasks and DDS profiles in share/fdp/)"
fi
