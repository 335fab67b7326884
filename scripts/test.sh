#!/usr/bin/env bash
# Builds Tessera and runs the whole test suite (unit, MPI and integration
# tests) with CTest, as many tests at once as there are cores: a test that
# starts MPI ranks asks for as many cores as it has ranks (at most all of
# them), so it runs alone. Usage: scripts/test.sh [extra ctest arguments]
# Window tests need an X display; when there is none, the suite runs under
# xvfb-run so they run anyway. -noreset: an X server that resets when its last
# client leaves refuses the clients that connect during the reset, so a test
# that opens a display right after another closed one failed under load.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
cd "$build"
if [[ -z ${DISPLAY:-} ]] && command -v xvfb-run >/dev/null; then
  exec xvfb-run -a -s "-screen 0 1920x1200x24 -noreset" ctest --output-on-failure -j"$(nproc)" "$@"
fi
exec ctest --output-on-failure -j"$(nproc)" "$@"
