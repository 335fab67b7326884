#!/usr/bin/env bash
# Re-records the stored reference images of tests/tools/reference/: builds
# tessera-render and tessera-build, draws every scene of
# tests/tools/test_reference_images.py, prints per image what changed against
# the stored one (pixels off by more than the test's 2/255, pixels that differ
# at all, the largest difference) and overwrites those that differ at all.
# Look at the changed images (and say why in the commit) before committing.
#   scripts/record_references.sh [--dry-run]   --dry-run: print, write nothing
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_BUILD_DIR:-$root/build}
extra=()
case ${1:-} in
  "") ;;
  --dry-run) extra=(--dry-run) ;;
  *) echo "usage: scripts/record_references.sh [--dry-run]" >&2; exit 2 ;;
esac
"$root/scripts/setup.sh"
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo ${TESSERA_CMAKE_ARGS:-}
fi
cmake --build "$build" -j"$(nproc)" --target tessera-render tessera-build
exec python3 "$root/tests/tools/test_reference_images.py" --bin "$build/bin" \
  --out "$build/test-output/record_references" --record "${extra[@]}"
