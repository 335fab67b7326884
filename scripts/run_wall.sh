#!/usr/bin/env bash
# The main job: builds Tessera if needed, then starts a simulated wall on this
# machine (one tessera-server rank per tile under mpiexec, headless) and the
# headless tessera-client playing a camera path over the built-in plant scene,
# or over your own mesh or dataset the orbit generated around it.
# Writes mosaics, the full-resolution wall image of the last frame, the
# statistics CSV and a summary into one output folder.
#
#   scripts/run_wall.sh                      # 2x2 wall, 2M-triangle plant, built-in fly-through
#   scripts/run_wall.sh --triangles 200000 --frames 30 --out out/small
#   scripts/run_wall.sh --mesh my.obj        # your mesh, the orbit fitted to its bounds
#   scripts/run_wall.sh --window --interactive   # real windows per tile + the interactive client
#   scripts/run_wall.sh --dataset out/plant20m.tess   # out of core, a dataset from tessera-build
#   scripts/run_wall.sh --renderer embree    # the tiles ray-traced on the CPU
#   scripts/run_wall.sh --window --wall config/projectors_2_small.json   # two blended projectors
#
# Every option is listed by --help.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_BUILD_DIR:-$root/build}

wall=$root/config/wall_2x2.json
plant_path=$root/config/paths/plant_flythrough.path
path=
triangles=2000000
seed=1
frames=
rate=10
out=$root/out/wall
port=${TESSERA_PORT:-7450}
display=headless
interactive=0
mesh=
dataset=
write_path=
renderer=gl
server_args=()
thumb=
mosaic_every=10

usage() {
  cat <<USAGE
Usage: scripts/run_wall.sh [options]
  --wall FILE        wall configuration (default config/wall_2x2.json)
  --path FILE        camera path to play (default: the plant's config/paths/plant_flythrough.path;
                     with --mesh or --dataset, the orbit generated around the scene: a full turn
                     in 24 s about the view that fits its bounds, see common/camera_fit.h)
  --triangles N      triangles of the built-in plant scene (default 2000000)
  --seed S           seed of the plant generator (default 1)
  --mesh FILE        draw this .obj/.ply/.stl instead of the plant
  --dataset DIR      draw this dataset (tessera-build) out of core instead of a scene in memory
  --write-path FILE  also write the camera path played (e.g. the generated orbit) to FILE
  --renderer R       tessera-server --renderer: gl (OpenGL, default) or embree (ray-traced on the CPU,
                     a scene in memory or --dataset)
  --server-args "A"  more tessera-server options, e.g. "--cache-mb 256 --error-px 2" (see tessera-server --help)
  --frames N         play at most N frames of the path (default: all of it)
  --rate HZ          path sampling rate, frames per second of path time (default 10)
  --out DIR          output folder (default out/wall)
  --port P           client port (default 7450, or \$TESSERA_PORT)
  --thumb-factor F   thumbnail downsampling factor, 1..64 (default auto: the largest whose mosaic
                     still fills the client's ~1280x800 mosaic view at 1:1 or better)
  --mosaic-every K   write a mosaic PNG every K frames (default 10)
  --window           show each tile in its own window, where the wall file places it; without a
                     DISPLAY (and without --interactive), on a virtual X screen (xvfb-run), whose
                     windows the captures show
  --interactive      run the interactive client instead of playing the path (it starts from the
                     path's first keyframe, or from the view that fits the scene; R re-fits)
The depth range of every camera follows the scene's size (tessera-client --near/--far).
A last frame that shows nothing but the background is warned about.
USAGE
}

all_args=("$@")
while (($#)); do
  case $1 in
    --wall) wall=$2; shift 2 ;;
    --path) path=$2; shift 2 ;;
    --write-path) write_path=$2; shift 2 ;;
    --renderer) renderer=$2; shift 2 ;;
    --triangles) triangles=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --mesh) mesh=$2; shift 2 ;;
    --dataset) dataset=$2; shift 2 ;;
    --server-args) read -r -a more <<<"$2"; server_args+=("${more[@]}"); shift 2 ;;
    --frames) frames=$2; shift 2 ;;
    --rate) rate=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --port) port=$2; shift 2 ;;
    --thumb-factor) thumb=$2; shift 2 ;;
    --mosaic-every) mosaic_every=$2; shift 2 ;;
    --window) display=window; shift ;;
    --interactive) interactive=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "run_wall.sh: unknown option $1" >&2; usage >&2; exit 1 ;;
  esac
done

if ((interactive)) && [[ -z ${DISPLAY:-} ]]; then
  echo "run_wall.sh: --interactive needs an X display for its window, and DISPLAY is unset" >&2
  exit 1
fi
if [[ $display == window && -z ${DISPLAY:-} && -z ${TESSERA_UNDER_XVFB:-} ]]; then
  if ! command -v xvfb-run >/dev/null; then
    echo "run_wall.sh: --window needs an X display: DISPLAY is unset and xvfb-run is missing (scripts/setup.sh)" >&2
    exit 1
  fi
  echo "run_wall.sh: no DISPLAY; the windows open on a virtual X screen (xvfb-run)"
  TESSERA_UNDER_XVFB=1 exec xvfb-run -a -s "-screen 0 1920x1200x24 -noreset" "$0" "${all_args[@]}"
fi

"$root/scripts/build.sh" >/dev/null
mpiexec=$(sed -n 's/^TESSERA_MPIEXEC:INTERNAL=//p' "$build/CMakeCache.txt")
mpiexec=${mpiexec:-mpiexec.mpich}
# The tiles listed (a projector wall's, or a grid's with stereo pairs), else
# a grid wall's columns x rows.
tiles=$(python3 -c 'import json,sys; f=json.load(open(sys.argv[1])); w=f["wall"]
print(len(f["tiles"]) if "tiles" in f else int(w["columns"])*int(w["rows"]))' "$wall" 2>/dev/null || echo 0)
if ((tiles < 1)); then
  # Let the client say what is wrong with the file (field, valid values).
  "$build/bin/tessera-client" --wall "$wall" --path "${path:-$plant_path}" --connect-timeout 1 --out "$(mktemp -d)" >&2 || exit 1
  exit 1
fi

mkdir -p "$out"
rm -f "$out"/mosaic_*.png "$out"/tile*_seq*.png "$out"/wall_seq*.png "$out"/wall_last_frame.png "$out"/wall_last_frame_lit.png "$out"/wall_last_frame_right.png \
  "$out"/stats.csv "$out"/summary.txt "$out"/summary.json
scene=(--triangles "$triangles" --seed "$seed")
[[ -n $mesh ]] && scene=(--mesh "$mesh")
# Out of core the servers say what they chose (LOD, visibility, prefetch) and their peak memory.
quiet=(--quiet)
[[ -n $dataset ]] && scene=(--dataset "$dataset") && quiet=()

# The camera path: the one given; the plant's own fly-through; or, for any
# other scene, none: the client fits its views to the bounds tile 0 reports.
camera=()
if [[ -n $path ]]; then
  camera=(--path "$path")
elif [[ -z $mesh && -z $dataset ]]; then
  camera=(--path "$plant_path")
elif ((!interactive)); then
  camera=(--orbit)
fi
client=("$build/bin/tessera-client" --wall "$wall" --port "$port" --out "$out" --mosaic-every "$mosaic_every")
if ((interactive)); then
  client+=(--interactive ${camera[@]+"${camera[@]}"} --quit-servers-on-exit)
else
  client+=("${camera[@]}" --rate "$rate" --capture-last --summary-json "$out/summary.json")
  [[ -n $frames ]] && client+=(--frames "$frames")
  [[ -n $write_path ]] && client+=(--write-path "$write_path")
fi
thumb_args=()
[[ -n $thumb ]] && thumb_args=(--thumb-factor "$thumb")

what=${dataset:+dataset $dataset}
flight=${path:-the orbit generated around the scene}
[[ -z $path && -z $mesh && -z $dataset ]] && flight=$plant_path
((interactive)) && [[ -z $path && ( -n $mesh || -n $dataset ) ]] && flight="the view that fits the scene"
echo "Tessera: $tiles tiles ($(basename "$wall")), scene: ${what:-${mesh:-plant of $triangles triangles}}, camera: $flight, renderer: $renderer, output: $out"
"${client[@]}" &
client_pid=$!
# llvmpipe threads per rank: the machine's cores shared among the ranks.
lp_threads=$(( $(nproc) / tiles )); ((lp_threads >= 1)) || lp_threads=1
LP_NUM_THREADS=$lp_threads "$mpiexec" -n "$tiles" "$build/bin/tessera-server" --wall "$wall" \
  --client "127.0.0.1:$port" "${scene[@]}" --renderer "$renderer" ${thumb_args[@]+"${thumb_args[@]}"} --capture-dir "$out" \
  --display "$display" ${quiet[@]+"${quiet[@]}"} ${server_args[@]+"${server_args[@]}"} &
servers_pid=$!

first_status=0
wait -n "$client_pid" "$servers_pid" || first_status=$?
if kill -0 "$client_pid" 2>/dev/null; then
  # The servers went first. Status 0: they quit because the client told
  # them to, and the client is still writing its summary and images (under
  # a sanitizer its exit takes seconds); give it a minute.
  if ((first_status == 0)); then
    for _ in $(seq 1 600); do kill -0 "$client_pid" 2>/dev/null || break; sleep 0.1; done
  fi
  if kill -0 "$client_pid" 2>/dev/null; then
    echo "run_wall.sh: the tile servers exited (status $first_status) before the client finished (see their messages above)" >&2
    kill "$client_pid" 2>/dev/null || true
    wait "$client_pid" 2>/dev/null || true
    exit 1
  fi
fi
client_status=0
wait "$client_pid" || client_status=$?
if ((client_status != 0)); then
  echo "run_wall.sh: tessera-client failed (status $client_status); stopping the tile servers" >&2
  kill "$servers_pid" 2>/dev/null || true
  wait "$servers_pid" 2>/dev/null || true
  exit "$client_status"
fi
# The client asked the servers to quit; give them a moment to flush.
for _ in $(seq 1 100); do kill -0 "$servers_pid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$servers_pid" 2>/dev/null; then
  echo "run_wall.sh: tile servers did not exit after the quit message; stopping them" >&2
  kill "$servers_pid" 2>/dev/null || true
fi
servers_status=0
wait "$servers_pid" || servers_status=$?
last=$(ls "$out"/wall_seq??????.png 2>/dev/null | sort | tail -n 1 || true)
if [[ -n $last ]]; then
  mv -f "$last" "$out/wall_last_frame.png"
  echo "full-resolution wall image of the last frame: $out/wall_last_frame.png"
  # A projector wall: also the wall as its blended projectors light it; a
  # stereo wall: the right eye's (wall_last_frame.png is the left eye's).
  if [[ -f ${last%.png}_lit.png ]]; then
    mv -f "${last%.png}_lit.png" "$out/wall_last_frame_lit.png"
    echo "the same frame as the projectors light the wall (final passes summed in light): $out/wall_last_frame_lit.png"
  fi
  if [[ -f ${last%.png}_right.png ]]; then
    mv -f "${last%.png}_right.png" "$out/wall_last_frame_right.png"
    echo "the right eye's (wall_last_frame.png is the left eye's): $out/wall_last_frame_right.png"
  fi
  # Nothing but the background (render/gl_common.h kBackground) in the
  # last frame: the camera missed the scene.
  if command -v oiiotool >/dev/null && command -v idiff >/dev/null; then
    size=$(oiiotool --info "$out/wall_last_frame.png" 2>/dev/null | sed -n 's/.* : *\([0-9]*\) x *\([0-9]*\),.*/\1x\2/p')
    if [[ -n $size ]] && oiiotool --pattern constant:color=0.10,0.12,0.15 "$size" 3 -d uint8 -o "$out/.background.png" 2>/dev/null; then
      # idiff exits 0 only when no pixel differs by more than the threshold.
      if idiff -fail 0.02 -failpercent 0 "$out/wall_last_frame.png" "$out/.background.png" >/dev/null 2>&1; then
        echo "run_wall.sh: warning: the last frame shows nothing of the scene (every pixel is the background);" \
          "the camera path misses it (without --path, a mesh or dataset gets an orbit that fits it)" >&2
      fi
      rm -f "$out/.background.png"
    fi
  fi
fi
exit "$servers_status"
