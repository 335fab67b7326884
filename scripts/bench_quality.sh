#!/usr/bin/env bash
# Image error against frame time. On one scene (by default a generated plant,
# built once and kept in out/datasets/; or a mesh file, --mesh) and camera
# path (the plant's interior walk or exterior orbit; another scene's
# generated orbit unless --path), sweeps the quality settings (triangle
# budget, screen-space error threshold, approximate against conservative
# visibility, LOD on or off) and reports for each its median and
# 95th-percentile frame time and the image error of every compared frame
# against a reference drawn conservatively at the finest level
# (--visibility conservative --lod off, waiting for every wanted node); the
# in-memory draw-everything path of the same triangles runs on the same
# frames for the speed-up. Every row names its scene. Writes
# out/bench_quality/quality.csv, quality_frames.csv, quality_table.txt and
# quality.png (error against median frame time, one point per setting, the
# Pareto front marked). With --targets F,F,...: the defaults held at each
# frame rate (--target-fps), in quality_targets.txt and quality_targets.png
# (frame time and error against the target). And one run of the defaults in
# which the camera rests at --rest-stops of the compared frames
# (tessera-client --rest-at): the time from each stop to the wall's exact
# image, and that image against the reference (quality_rest.txt).
#
#   scripts/bench_quality.sh                   # 20M-triangle plant, interior path
#   scripts/bench_quality.sh --path exterior
#   scripts/bench_quality.sh --mesh scan.ply   # a mesh: built once (cached by its bytes), its orbit
#   scripts/bench_quality.sh --points points:clustered:10000000:1 --server-args "--cache-mb 1024 --gpu-mb 1024"
#                                              # a point cloud (a generator, PLY or HDF5 file): error
#                                              # thresholds and point budgets against every point drawn
#   scripts/bench_quality.sh --small --check   # CI: 300k triangles, 20 frames, 320x256 tiles, 64 MiB
#                                              # cache and arena, 4 settings; checks the outputs parse
#                                              # and, on the plant, clear the small mode's floors
#
# Options (after --small, which only sets defaults, any of them may follow):
#   --mesh FILE  --points SPEC|FILE  --build-args "..." (tessera-build options)  --datasets DIR (the cache)
#   --triangles N  --seed S (the plant)  --wall FILE  --path interior|exterior|FILE
#   --dataset DIR (built already: with --mesh FILE it came from, or --plant; alone only with --no-baseline)
#   --rate HZ  --frames N  --compare-every K  --threshold T  --reference-wait-ms MS
#   --server-args "..."  --no-baseline  --out DIR  --check  --no-build
#   --targets F,F,...  --rest-stops N (4; --small: 1; 0: none)  --rest-s S (30)
#   --no-sweep (the reference, the targets and the resting run only)
#   scripts/bench_quality.sh --no-sweep --no-baseline --path exterior --targets 0.5,1,2 --rest-stops 0
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bench=quality_bench.py
small_args=(--small --triangles 300000 --frames 20 --compare-every 2 --wall "$root/config/wall_2x2_small.json"
            --server-args "--gpu-mb 64 --cache-mb 64"
            --out "$root/out/bench_quality_small")
source "$root/scripts/bench_wrapper.sh" "$@"
