#!/usr/bin/env bash
# Builds the threaded code's tests with ThreadSanitizer in their own build
# directory and runs them; exits non-zero on a failed test or any
# ThreadSanitizer report (system libraries that are not instrumented are
# suppressed by name in scripts/sanitizers/tsan.supp). Only the targets those
# tests need are built:
#   test_ooc    the geometry cache and its fetch threads (tests/ooc)
#   test_server_link    the server's camera link against the client's tile
#                        hub over loopback sockets, each on its Asio thread
#   test_client the tile hub against fake tiles, the write queues,
#                        the client's statistics and monitor
#   test_raytrace_pool   the ray tracer's per-rank thread pool (the traced
#                        images stay out: Embree and TBB are not instrumented)
# Usage: scripts/tsan.sh [gtest arguments, e.g. --gtest_filter=CacheStorm*]
# Environment: TESSERA_TSAN_BUILD_DIR (default build-tsan), TESSERA_TSAN_JOBS
# (default: the cores), CC and CXX (default clang and clang++, which build
# these targets with the sanitizer faster than GCC; read when the build
# directory is configured). Line tables only (-g1): all a report needs.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_TSAN_BUILD_DIR:-$root/build-tsan}
jobs=${TESSERA_TSAN_JOBS:-$(nproc)}
flags="-fsanitize=thread -fno-omit-frame-pointer"
targets=(test_ooc test_server_link test_client test_raytrace_pool)

if [[ ! -f $build/CMakeCache.txt ]]; then
  mkdir -p "$build"
  CC=${CC:-clang} CXX=${CXX:-clang++} cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DCMAKE_C_FLAGS_DEBUG="-O1 -g1" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" >"$build/configure.log" 2>&1 ||
    { cat "$build/configure.log"; exit 1; }
fi
cmake --build "$build" --target "${targets[@]}" -j"$jobs"

log=$(mktemp)
trap 'rm -f "$log"' EXIT
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1 suppressions=$root/scripts/sanitizers/tsan.supp ${TSAN_OPTIONS:-}"
gtest_args=("$@")
run() { "$@" "${gtest_args[@]}" 2>&1 | tee -a "$log"; return "${PIPESTATUS[0]}"; }
for target in "${targets[@]}"; do
  status=0
  run "$build/bin/$target" || status=$?
  # Kernels with wide mmap randomisation break older TSan runtimes before
  # main(); without address randomisation the same binary runs.
  if [[ $status -ne 0 ]] && grep -q "unexpected memory mapping" "$log"; then
    echo "tsan.sh: rerunning $target without address space randomisation (setarch -R)"
    status=0
    : >"$log"
    run setarch "$(uname -m)" -R "$build/bin/$target" || status=$?
  fi
  if grep -q "WARNING: ThreadSanitizer" "$log"; then
    echo "tsan.sh: ThreadSanitizer reported a problem in $target (see above)" >&2
    exit 1
  fi
  if [[ $status -ne 0 ]]; then
    echo "tsan.sh: $target failed (exit $status)" >&2
    exit "$status"
  fi
  : >"$log"
done
echo "tsan.sh: ${targets[*]} clean under ThreadSanitizer"
