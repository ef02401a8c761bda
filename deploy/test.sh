#!/usr/bin/env bash
# Installs what fdp needs, builds, and runs the default test suite (ctest).
#   deploy/test.sh [ctest args...]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${FDP_BUILD_DIR:-$here/build}
"$here/deploy/setup.sh" "$build"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
cd "$build"
ctest --output-on-failure -j "${FDP_TEST_JOBS:-2}" "$@"
