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
differ=()
for f in "${files[@]}"; do
  if ! "$program" --dry-run -Werror "$f" >/dev/null 2>&1; then differ+=("$f"); fi
done
if ((${#differ[@]})); then
  printf '%s\n' "${differ[@]}"
  echo "format.sh: ${#differ[@]} of ${#files[@]} files differ from .clang-format's layout; scripts/format.sh lays them out" >&2
  exit 1
fi
echo "format.sh: all ${#files[@]} files as .clang-format lays them out"
