#!/usr/bin/env bash
# Out-of-core rendering against drawing everything in memory. On one scene
# (by default a generated plant, built once and kept in out/datasets/; or a
# mesh file, --mesh) and a 2x2 wall of 1280x1024 tiles, along each camera
# path (the plant's interior fly-through and exterior orbit; another scene's
# generated orbit unless --path): median and 95th-percentile frame time of
# the out-of-core default against the in-memory draw-everything path of the
# same triangles in the same run (the speed-up as a ratio), image accuracy of
# the out-of-core frames against the draw-everything frames of the same
# cameras (share of correct pixels, PSNR), and the share of stall frames
# with and without prefetching under a frame-rate cap. Every row names its
# scene. Prints a table and writes out/bench_ooc/ooc.csv, ooc_frames.csv (one
# row per frame) and ooc_table.txt; each run's logs, stats.csv and captured
# images are under out/bench_ooc/<path>/<setting>/.
#
#   scripts/bench_ooc.sh                      # 20M-triangle plant, both paths, whole paths
#   scripts/bench_ooc.sh --renderer embree    # the out-of-core tiles ray-traced
#   scripts/bench_ooc.sh --small              # quick check: 300k triangles, 20 frames, 320x256 tiles,
#                                             # 64 MiB cache and GPU arena, PLP budget 20000 (CI adds
#                                             # --check: the outputs parse and clear the floors)
#   scripts/bench_ooc.sh --mesh scan.ply      # a mesh: built once (cached by its bytes), its orbit
#   scripts/bench_ooc.sh --mesh scan.ply --path walk.path --frames 100
#   scripts/bench_ooc.sh --triangles 5000000 --frames 100 --server-args "--cache-mb 128"
#
# Options (after --small, which only sets defaults, any of them may follow):
#   --mesh FILE  --build-args "..." (tessera-build options for its dataset)  --datasets DIR (the cache)
#   --triangles N  --seed S (the plant)  --dataset DIR (built already: with --mesh FILE, or --plant)
#   --wall FILE  --paths interior,exterior,FILE  --path FILE (repeatable)
#   --rate HZ  --frames N  --compare-frames K  --max-fps F  --threshold T
#   --plp-budget N (triangles per tile of the approximate-visibility run, default 400000; 0: no such run)
#   --renderer gl|embree (tessera-server's option for the out-of-core runs; embree adds a ray-traced
#   draw-everything run, the reference of their images; GL drawing everything stays the speed baseline)
#   --grown-triangles N (the plant: one more out-of-core run on the plant of N triangles; "x default" is
#   its frame time over the default run's)
#   --back-faces auto|cull|draw (tessera-server's option for every run, drawing everything included)
#   --server-args "..." (more options for the out-of-core runs)  --out DIR
#   --check (the outputs parse and name the scene; after --small on the plant, the figures clear the
#   small mode's floors, stated in bench/ooc_bench.py)
#   --no-build (use the build in ${TESSERA_BUILD_DIR:-build} as it is)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bench=ooc_bench.py
small_args=(--small --triangles 300000 --frames 20 --compare-frames 4 --wall "$root/config/wall_2x2_small.json"
            --server-args "--gpu-mb 64 --cache-mb 64" --plp-budget 20000
            --out "$root/out/bench_ooc_small")
source "$root/scripts/bench_wrapper.sh" "$@"
