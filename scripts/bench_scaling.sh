#!/usr/bin/env bash
# Scaling from 1 to N servers. One scene (by default a generated plant, built
# once and kept in out/datasets/; or a mesh file, --mesh) and one camera path
# (the plant's interior fly-through; another scene's generated orbit unless
# --path) on walls of 1, 2, 4 and 8 servers (1x1, 2x1, 2x2, 4x2), in strong
# mode (2560x2048 pixels in all, split into more tiles) and weak mode
# (1280x1024 tiles, the wall grows), each wall once out of core and once
# drawing the same triangles in memory on the same frames. Reports per wall:
# frame time (wall clock), barrier wait, per-server CPU time per frame (mean
# and max; their ratio is the load imbalance), the speed-up and efficiency
# those CPU times predict for a cluster, triangles drawn summed over servers
# against one server (sort-first duplication), bytes read per server. On a
# machine with fewer cores than servers the wall clock cannot show the
# speed-up; the CPU figures can. Every row names its scene. Writes
# out/bench_scaling/scaling.csv, scaling_table.txt and scaling.png.
#
#   scripts/bench_scaling.sh                   # 10M-triangle plant, 100 frames
#   scripts/bench_scaling.sh --path exterior --frames 0
#   scripts/bench_scaling.sh --mesh scan.ply --servers 1,2,4
#   scripts/bench_scaling.sh --small --check   # CI: 300k triangles, 12 frames, 640x512 in all / 320x256
#                                              # tiles, 64 MiB cache and arena; checks the outputs parse
#                                              # and, on the plant, clear the small mode's floors
#
# Options (after --small, which only sets defaults, any of them may follow):
#   --mesh FILE  --build-args "..." (tessera-build options for its dataset)  --datasets DIR (the cache)
#   --triangles N  --seed S (the plant)  --path interior|exterior|FILE
#   --dataset DIR (built already: with --mesh FILE it came from, or --plant; alone only with --no-baseline)
#   --rate HZ  --frames N  --warmup N  --servers 1,2,4,8  --modes strong,weak  --total-px WxH  --tile-px WxH
#   --server-args "..."  --no-baseline  --out DIR  --check  --no-build
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bench=scaling_bench.py
small_args=(--small --triangles 300000 --frames 12 --warmup 2 --total-px 640x512 --tile-px 320x256
            --server-args "--gpu-mb 64 --cache-mb 64"
            --out "$root/out/bench_scaling_small")
source "$root/scripts/bench_wrapper.sh" "$@"
