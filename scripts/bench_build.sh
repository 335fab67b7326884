#!/usr/bin/env bash
# Builder throughput: tessera-build end to end (partition, levels of detail,
# HLOD, visibility coefficients) on generated inputs under --memory 1G, one
# row per input: triangles, seconds, M input triangles/s, peak RSS (from
# /usr/bin/time -v), bytes per input triangle on disk.
#   scripts/bench_build.sh            plant and iso at 10M and 50M triangles
#   scripts/bench_build.sh --small    plant and iso at 1M (a quick check)
#   scripts/bench_build.sh --plant-only [--small]   leave out the isosurface
# Extra environment: BUILD (default build), OUT (default out/bench_build),
# MEMORY (default 1G), THREADS (default: the tool's, one per hardware thread).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
OUT=${OUT:-out/bench_build}
MEMORY=${MEMORY:-1G}
sizes=(10000000 50000000)
kinds=(plant iso)
for a in "$@"; do
  case "$a" in
    --small) sizes=(1000000) ;;
    --plant-only) kinds=(plant) ;;
    -h|--help) sed -n 2,11p "$0"; exit 0 ;;
    *) echo "bench_build.sh: unknown option $a (valid: --small, --plant-only)" >&2; exit 2 ;;
  esac
done
tool="$BUILD/bin/tessera-build"
if [[ ! -x "$tool" ]]; then
  cmake --build "$BUILD" --target tessera-build -j2 >/dev/null
fi
mkdir -p "$OUT"
threads_arg=()
[[ -n "${THREADS:-}" ]] && threads_arg=(--threads "$THREADS")
printf '%-16s %12s %9s %9s %12s %10s %8s\n' input triangles seconds "Mtri/s" "peak_MiB" "B/tri" "cpu_s"
for kind in "${kinds[@]}"; do
  for n in "${sizes[@]}"; do
    spec="$kind:$n:1"
    log="$OUT/$kind-$n.log"
    /usr/bin/time -v "$tool" "$spec" -o "$OUT/$kind-$n.tess" --overwrite --memory "$MEMORY" "${threads_arg[@]}" \
      >"$log" 2>&1 || { echo "$spec: tessera-build failed, see $log" >&2; continue; }
    tris=$(awk '/^triangles in/ {print $3}' "$log")
    secs=$(awk '/^time  / {print $2}' "$log")
    bpt=$(awk '/^on disk/ {print $5}' "$log")
    rss_kb=$(awk -F: '/Maximum resident set size/ {gsub(/ /, "", $2); print $2}' "$log")
    cpu=$(awk -F: '/User time|System time/ {s += $2} END {printf "%.1f", s}' "$log")
    awk -v i="$spec" -v t="$tris" -v s="$secs" -v r="$rss_kb" -v b="$bpt" -v c="$cpu" \
      'BEGIN {printf "%-16s %12d %9.2f %9.3f %12.1f %10s %8s\n", i, t, s, t / s / 1e6, r / 1024, b, c}'
    rm -rf "$OUT/$kind-$n.tess"
  done
done
echo "load average while running: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores (logs in $OUT)"
