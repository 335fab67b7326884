#!/usr/bin/env bash
# Lays out every C and C++ file git tracks as .clang-format says (Debian 12's
# clang-format 14, which scripts/setup.sh installs), or with --check changes
# nothing and lists the files that differ: exit 1 when there is one (the
# suite's layout_format test runs that).
# Usage: scripts/format.sh [--check] [--clang-format PROGRAM]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
check=0
program=clang-format
while (($#)); do
  case $1 in
    --check) check=1 ;;
    --clang-format) program=$2; shift ;;
    -h|--help) sed -n '2,6p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "format.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
cd "$root"
mapfile -t files < <(git ls-files '*.c' '*.cpp' '*.h')
if ((check == 0)); then
  "$program" -i "${files[@]}"
  echo "format.sh: ${#files[@]} files laid out"
  exit 0
fi
# One run over every file (a run a file cost 30 s of the suite); the files
# that differ are those its diagnostics name.
status=0
report=$("$program" --dry-run -Werror "${files[@]}" 2>&1) || status=$?
mapfile -t differ < <(grep -oE '^[^:]+:[0-9]+:[0-9]+: (error|warning): ' <<<"$report" | cut -d: -f1 | sort -u)
if ((status != 0 && ${#differ[@]} == 0)); then
  printf '%s\n' "$report" >&2
  echo "format.sh: $program failed (exit $status) without naming a file" >&2
  exit 1
fi
if ((${#differ[@]})); then
  printf '%s\n' "${differ[@]}"
  echo "format.sh: ${#differ[@]} of ${#files[@]} files differ from .clang-format's layout; scripts/format.sh lays them out" >&2
  exit 1
fi
echo "format.sh: all ${#files[@]} files as .clang-format lays them out"
