#!/usr/bin/env bash
# Runs a command line for a test and passes only when it exits with STATUS
# and a line of its output (stdout and stderr) matches REGEX (grep -E).
# CTest's PASS_REGULAR_EXPRESSION alone would ignore the exit status: a
# command that printed the line and then failed, or crashed, would pass.
# Each FILE named by --fresh is removed first, so that a later test never
# reads what an earlier run left there.
#   expect_output.sh [--fresh FILE]... STATUS REGEX COMMAND [ARG]...
set -uo pipefail
fresh=()
while [[ $# -gt 0 && $1 == --fresh ]]; do
  fresh+=("$2")
  shift 2
done
if [[ $# -lt 3 ]]; then
  echo "usage: expect_output.sh [--fresh FILE]... STATUS REGEX COMMAND [ARG]..." >&2
  exit 2
fi
want_status=$1
regex=$2
shift 2
if ((${#fresh[@]} > 0)); then rm -f -- "${fresh[@]}"; fi
output=$("$@" 2>&1)
status=$?
printf '%s\n' "$output"
ok=1
if [[ $status -ne $want_status ]]; then
  echo "expect_output: FAIL: $1 exited with status $status, expected $want_status"
  ok=0
fi
if ! grep -Eq -- "$regex" <<<"$output"; then
  echo "expect_output: FAIL: no line of the output matches: $regex"
  ok=0
fi
for f in "${fresh[@]}"; do
  if [[ $want_status -eq 0 && ! -s $f ]]; then
    echo "expect_output: FAIL: $f was not written"
    ok=0
  fi
done
((ok)) && echo "expect_output: exit status $status and output as expected"
((ok))
