#!/usr/bin/env bash
# Installs what is missing (scripts/setup.sh) and builds Tessera into
# ${TESSERA_BUILD_DIR:-build}. Incremental: a second run only rebuilds what changed.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_BUILD_DIR:-$root/build}
"$root/scripts/setup.sh"
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo ${TESSERA_CMAKE_ARGS:-}
fi
cmake --build "$build" -j"$(nproc)"
