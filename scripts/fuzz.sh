#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang (AddressSanitizer and
# UndefinedBehaviorSanitizer included) in build-fuzz and runs each target for
# a fixed time, as many at once as there are cores. Each starts from its
# stored inputs (tests/fuzz/corpus/<target>, tests/fuzz/regressions/<target>),
# with the dictionary tests/fuzz/dict/<target>.dict where there is one; inputs that
# find new coverage go to build-fuzz/fuzz-corpus/<target>, outside the
# repository, so later runs build on them. Prints per target the executions
# and the corpus size, then the totals. Exits non-zero when a target crashes,
# leaks, hangs (10 s for one input) or runs out of memory (2 GiB), naming the
# file libFuzzer saved the input to: store it under
# tests/fuzz/regressions/<target>/ once fixed.
# Usage: scripts/fuzz.sh [--seconds S] [--target NAME]... [--no-build] [--list]
#   --seconds S   run time of each target (default 20)
#   --target NAME only this target (repeatable; default all)
# Environment: TESSERA_FUZZ_BUILD_DIR (default build-fuzz), TESSERA_FUZZ_JOBS
# (build jobs and targets run at once, default: the cores), TESSERA_FUZZ_ARGS
# (more libFuzzer flags).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_FUZZ_BUILD_DIR:-$root/build-fuzz}
jobs=${TESSERA_FUZZ_JOBS:-$(nproc)}
all_targets=(protocol ply obj stl wall_config camera_path hierarchy cells payload dataset_reader point_payload hdf5_plan)
seconds=20
targets=()
do_build=1
while (($#)); do
  case $1 in
    --seconds) seconds=$2; shift 2 ;;
    --target) targets+=("$2"); shift 2 ;;
    --no-build) do_build=0; shift ;;
    --list) printf '%s\n' "${all_targets[@]}"; exit 0 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "fuzz.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
((${#targets[@]})) || targets=("${all_targets[@]}")
for t in "${targets[@]}"; do
  [[ " ${all_targets[*]} " == *" $t "* ]] || { echo "fuzz.sh: unknown target '$t'; valid: ${all_targets[*]}" >&2; exit 2; }
done
[[ $seconds =~ ^[0-9]+$ ]] && ((seconds > 0)) || { echo "fuzz.sh: --seconds needs a positive integer" >&2; exit 2; }

if ((do_build)); then
  command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (scripts/setup.sh installs clang)" >&2; exit 1; }
  if [[ ! -f $build/CMakeCache.txt ]]; then
    mkdir -p "$build"
    CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTESSERA_FUZZ=ON \
      >"$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
  fi
  cmake --build "$build" -j"$jobs" --target "${targets[@]/#/fuzz_}"
fi

# The targets' scratch files (the dataset reader's directory, spill files) in
# memory where possible: rewriting a file on disk per input is 10x slower.
tmp_parent=$build
[[ -d /dev/shm && -w /dev/shm ]] && tmp_parent=/dev/shm
TMPDIR=$(mktemp -d "$tmp_parent/tessera-fuzz.XXXXXX")
export TMPDIR
trap 'rm -rf "$TMPDIR"' EXIT
export ASAN_OPTIONS="abort_on_error=0:detect_leaks=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"

# One target: its log and exit status under $build (fuzz-<target>.log,
# fuzz-<target>.status), read back below in the targets' order.
fuzz_one() {
  local t=$1 work=$build/fuzz-corpus/$1 artifacts=$build/fuzz-artifacts/$1 status=0
  rm -f "$build/fuzz-$t.status"  # none left from an earlier run
  mkdir -p "$work" "$artifacts"
  local seeds=("$root/tests/fuzz/corpus/$t") dict=()
  [[ -d $root/tests/fuzz/regressions/$t ]] && seeds+=("$root/tests/fuzz/regressions/$t")
  [[ -f $root/tests/fuzz/dict/$t.dict ]] && dict=(-dict="$root/tests/fuzz/dict/$t.dict")
  # shellcheck disable=SC2086
  "$build/bin/fuzz_$t" "$work" "${seeds[@]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=16384 -print_final_stats=1 -artifact_prefix="$artifacts/" "${dict[@]}" ${TESSERA_FUZZ_ARGS:-} \
    >"$build/fuzz-$t.log" 2>&1 || status=$?
  echo "$status" >"$build/fuzz-$t.status"
}
for t in "${targets[@]}"; do
  while (($(jobs -rp | wc -l) >= jobs)); do wait -n || true; done
  fuzz_one "$t" &
done
wait

total_execs=0
total_corpus=0
failed=()
printf '%-15s %12s %10s %8s\n' target executions "corpus" "cov"
for t in "${targets[@]}"; do
  log=$build/fuzz-$t.log
  status=$(cat "$build/fuzz-$t.status")
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  done_line=$(grep -E '^#[0-9]+[[:space:]]+(DONE|INITED)' "$log" | tail -1 || true)
  corpus=$(sed -E -n 's/.* corp: ([0-9]+)\/.*/\1/p' <<<"$done_line")
  cov=$(sed -E -n 's/.* cov: ([0-9]+) .*/\1/p' <<<"$done_line")
  execs=${execs:-0}
  corpus=${corpus:-0}
  printf '%-15s %12s %10s %8s\n' "$t" "$execs" "$corpus" "${cov:--}"
  total_execs=$((total_execs + execs))
  total_corpus=$((total_corpus + corpus))
  if ((status != 0)); then
    input=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
    echo "fuzz.sh: fuzz_$t failed (exit $status); input: ${input:-none saved}; log: $log" >&2
    grep -E -m 12 'ERROR: |runtime error: |fuzz check failed|SUMMARY: |==ERROR|deadly signal|timeout|out-of-memory' \
      "$log" >&2 || tail -20 "$log" >&2
    failed+=("$t")
  fi
done
printf '%-15s %12s %10s\n' total "$total_execs" "$total_corpus"
if ((${#failed[@]})); then
  echo "fuzz.sh: ${#failed[@]} target(s) failed: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: ${#targets[@]} targets, ${seconds} s each, $jobs at once, $total_execs executions, no failure"
