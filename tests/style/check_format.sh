#!/usr/bin/env bash
# Every C++ source the repository tracks is formatted as .clang-format says.
set -euo pipefail
cd "$1"
git ls-files '*.cc' '*.h' | xargs clang-format --dry-run -Werror
echo "format-ok"
