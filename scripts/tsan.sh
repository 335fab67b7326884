#!/usr/bin/env bash
# Builds the geometry cache tests (tests/ooc) with ThreadSanitizer in their
# own build directory and runs them; exits non-zero on a failed test or any
# ThreadSanitizer report. Only the targets those tests need are built.
# Usage: scripts/tsan.sh [gtest arguments, e.g. --gtest_filter=CacheStorm*]
# Environment: TESSERA_TSAN_BUILD_DIR (default build-tsan), TESSERA_TSAN_JOBS
# (default 2), CXX (default: the system's c++).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_TSAN_BUILD_DIR:-$root/build-tsan}
jobs=${TESSERA_TSAN_JOBS:-2}
flags="-fsanitize=thread -fno-omit-frame-pointer -g -O1"

if [[ ! -f $build/CMakeCache.txt ]]; then
  mkdir -p "$build"
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" >"$build/configure.log" 2>&1 ||
    { cat "$build/configure.log"; exit 1; }
fi
cmake --build "$build" --target tessera_ooc_tests -j"$jobs"

log=$(mktemp)
trap 'rm -f "$log"' EXIT
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1 ${TSAN_OPTIONS:-}"
run() { "$@" "$build/bin/tessera_ooc_tests" "${gtest_args[@]}" 2>&1 | tee "$log"; return "${PIPESTATUS[0]}"; }
gtest_args=("$@")
status=0
run || status=$?
# Kernels with wide mmap randomisation break older TSan runtimes before main();
# without address randomisation the same binary runs.
if [[ $status -ne 0 ]] && grep -q "unexpected memory mapping" "$log"; then
  echo "tsan.sh: rerunning without address space randomisation (setarch -R)"
  status=0
  run setarch "$(uname -m)" -R || status=$?
fi
if grep -q "WARNING: ThreadSanitizer" "$log"; then
  echo "tsan.sh: ThreadSanitizer reported a problem (see above)" >&2
  exit 1
fi
if [[ $status -ne 0 ]]; then
  echo "tsan.sh: tests failed (exit $status)" >&2
  exit "$status"
fi
echo "tsan.sh: tessera_ooc_tests clean under ThreadSanitizer"
