#!/usr/bin/env bash
# Builds the whole project with AddressSanitizer and UndefinedBehaviorSanitizer
# in build-asan and runs the CTest suite under them, as many tests at once as
# there are cores. Clang by default: it builds this tree with the sanitizers
# in half the time GCC takes (clang 14 against GCC 12, 4.6 against 9.2 s for
# tests/builder/builder_test.cpp), and line tables (-g1) are all a report
# needs to name file and line; CC=gcc CXX=g++ builds it with GCC (the
# compiler of the ordinary build) in a fresh build directory. Undefined
# behaviour stops the process
# (-fno-sanitize-recover=all), so it fails the test it happens in; so does
# any memory error and, at exit, any leak. Reports that come from the system's
# libraries (Mesa/llvmpipe, MPICH and what they load) are suppressed by name
# in scripts/sanitizers/*.supp, never our code. Prints the build and test
# times.
# Usage: scripts/sanitize.sh [--quick] [extra ctest arguments]
#   --quick  unit tests only: leaves out the tests labelled "mpi" (the
#            integration tests, the MPI tests and the benchmarks' small modes)
# Environment: TESSERA_ASAN_BUILD_DIR (default build-asan), TESSERA_ASAN_JOBS
# (build jobs and tests at once, default: the cores), CC and CXX (default
# clang and clang++; read when the build directory is configured).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_ASAN_BUILD_DIR:-$root/build-asan}
jobs=${TESSERA_ASAN_JOBS:-$(nproc)}
quick=0
ctest_args=()
for a in "$@"; do
  if [[ $a == --quick ]]; then quick=1; else ctest_args+=("$a"); fi
done
flags="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"

start=$SECONDS
if [[ ! -f $build/CMakeCache.txt ]]; then
  mkdir -p "$build"
  cc=${CC:-clang} cxx=${CXX:-clang++}
  debug="-O1 -g1"  # line tables only; the build type's flags come last on a command line
  CC=$cc CXX=$cxx cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
    -DCMAKE_CXX_FLAGS_DEBUG="$debug" -DCMAKE_C_FLAGS_DEBUG="$debug" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" >"$build/configure.log" 2>&1 ||
    { cat "$build/configure.log"; exit 1; }
fi
cmake --build "$build" -j"$jobs"
build_s=$((SECONDS - start))

supp=$root/scripts/sanitizers
# dlclose() that keeps libraries mapped (keep_loaded.c), so that leaks of an
# unloaded driver are still attributed to it. Not instrumented, hence
# verify_asan_link_order=0.
gcc -shared -fPIC -O2 -o "$build/keep_loaded.so" "$supp/keep_loaded.c"
export LD_PRELOAD="$build/keep_loaded.so${LD_PRELOAD:+:$LD_PRELOAD}"
# intercept_tls_get_addr=0: LeakSanitizer's tracer read a stale dynamic-TLS
# range of the GL driver's libraries and crashed at exit (a GL test, 3 runs
# of 3 under CTest: "DTLS 40 at 0x2c05", "Tracer caught signal 11"). Without
# it, dynamic TLS blocks are no longer scanned as roots, which can only add
# leak reports, never hide one; the render and window tests report none.
export ASAN_OPTIONS="verify_asan_link_order=0:detect_leaks=1:halt_on_error=1:detect_stack_use_after_return=0:strict_string_checks=1:check_initialization_order=1:intercept_tls_get_addr=0:${ASAN_OPTIONS:-}"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0:${LSAN_OPTIONS:-}"
export UBSAN_OPTIONS="suppressions=$supp/ubsan.supp:print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
# Tests that measure the process's resident memory cannot pass under ASan
# (shadow memory and the free quarantine multiply it: under ASan the client's
# RSS grew by 225 MiB over load_short's second half); they run in the
# ordinary build.
rss_tests='^(Builder\.PeakMemoryOfABuildSeveralTimesLargerThanTheBudgetStaysUnderIt|ooc_memory|load_short)$'
if ((quick)); then ctest_args=(-LE mpi "${ctest_args[@]}"); fi
ctest_args=(-E "$rss_tests" "${ctest_args[@]}")

run_ctest() {
  if [[ -z ${DISPLAY:-} ]] && command -v xvfb-run >/dev/null; then
    xvfb-run -a -s "-screen 0 1920x1200x24 -noreset" ctest "$@"
  else
    ctest "$@"
  fi
}
start=$SECONDS
status=0
cd "$build"
junit=$build/sanitize-junit.xml
run_ctest --output-on-failure -j"$jobs" --output-junit "$junit" "${ctest_args[@]}" || status=$?
# Should LeakSanitizer's stop-the-world tracer still crash at a process's
# exit ("Tracer caught signal 11", see intercept_tls_get_addr above), no
# leak check ran, so it is neither a finding nor a pass. When every
# failure is that crash and nothing else, those tests run once more, and
# their second result stands.
if ((status != 0)) && crashed=$(python3 "$supp/tracer_crashes.py" "$junit") && [[ -n $crashed ]]; then
  echo "sanitize.sh: LeakSanitizer's tracer crashed at exit in: $(echo $crashed); running those once more"
  status=0
  run_ctest --output-on-failure -R "^($(echo $crashed | tr ' ' '|'))\$" || status=$?
fi
test_s=$((SECONDS - start))
mode=full; ((quick)) && mode=quick
echo "sanitize.sh ($mode): build ${build_s} s, tests ${test_s} s"
if ((status != 0)); then
  echo "sanitize.sh: tests failed under ASan/UBSan (exit $status); see the output above" >&2
  exit "$status"
fi
echo "sanitize.sh: clean under AddressSanitizer, LeakSanitizer and UndefinedBehaviorSanitizer"
