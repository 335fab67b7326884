#!/usr/bin/env bash
# The peer figure for Tessera's point rendering: ParaView 5.11 (Debian's
# pvbatch, drawing with Mesa's llvmpipe here) drawing a generated point cloud
# of two noisy concentric shells and a trefoil knot tube, offscreen, as
# one-pixel 'Points' and as 'Point Gaussian' splats of the mean spacing's
# radius, each over an orbit of K frames. Prints, per mode, the time to read
# the PLY, to give it cells (ConvertToPointCloud: ParaView's PLY reader
# makes none for a PLY without faces), the first frame (which builds the
# representation and uploads it) and the median of the other frames, with
# the pvbatch process's peak resident memory.
#
#   scripts/bench_peer.sh                          # 10M points, 2560x2048, 10 frames a mode
#   scripts/bench_peer.sh --points 1000000 --size 1280x1024 --frames 5   # a quick look
#   scripts/bench_peer.sh --points 100000000 --modes gaussian --max-rss-mb 10000
#
# Steps, each skipped when already done:
#   1. Installs ParaView (paraview, python3-paraview), Xvfb and numpy with
#      apt-get when pvbatch or they are missing (sudo when not root). ParaView
#      pulls in openmpi-bin, which takes over the mpirun and mpi (mpicc,
#      mpicxx) alternatives from MPICH; Tessera needs MPICH, so whenever those
#      point at OpenMPI and MPICH is installed they are set back to MPICH
#      (update-alternatives --set, which also keeps later installs from
#      moving them), and the script says so.
#   2. Generates the dataset with bench/peer/shells_knot.py (deterministic)
#      into DATA/shells_knot_<N>_s<SEED>.ply, default out/peer/data/.
#   3. Starts an Xvfb of the view's size when DISPLAY is unset (Debian's
#      ParaView makes its OpenGL context through GLX, even with
#      --force-offscreen-rendering, which then draws into a framebuffer
#      object), and stops it at the end.
#   4. Runs `pvbatch --force-offscreen-rendering bench/peer/paraview_points.py`
#      once per mode, each in its own process so that a mode's memory peak
#      is its own and each reads the file afresh (from the page cache).
#   5. Merges the figures (bench/peer/peer_table.py) and prints the table.
#
# Writes into OUT (default out/peer/<N>_<W>x<H>/): paraview_<mode>.json and
# .png (the figures; the orbit's last frame), pvbatch_<mode>.log, peer.json
# and peer_table.txt (all modes), xvfb.log when it started one.
#
# Options:
#   --points N (default 10000000)  --seed S (default 1)  --frames K (default 10)
#   --size WxH (default 2560x2048)  --modes points,gaussian (default both)
#   --zoom Z (the orbit's camera Z times closer than ParaView's fit; default 1)
#   --gaussian-radius R (world units; default the file's mean spacing)
#   --gaussian-preset NAME (ParaView's shader preset; default its own, 'Sphere')
#   --no-convert (draw the PLY reader's output as it is: shows that 'Points'
#   then draws nothing, the PLY having no cells; 'Point Gaussian' draws all the same)
#   --max-frame-s S (stop a mode's orbit after a frame over S seconds; default 60)
#   --max-rss-mb M (end a pvbatch whose resident memory passes M MiB; default no limit)
#   --out DIR  --data DIR (the dataset cache)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
python=/usr/bin/python3

usage() { sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; }

points=10000000
seed=1
frames=10
size=2560x2048
modes=points,gaussian
gaussian_radius=0
gaussian_preset=
max_frame_s=60
zoom=1
no_convert=()
max_rss_mb=0
out=
data=$root/out/peer/data
while (($#)); do
  case $1 in
    -h|--help) usage; exit 0 ;;
    --points) points=$2; shift ;;
    --seed) seed=$2; shift ;;
    --frames) frames=$2; shift ;;
    --size) size=$2; shift ;;
    --modes) modes=$2; shift ;;
    --gaussian-radius) gaussian_radius=$2; shift ;;
    --gaussian-preset) gaussian_preset=$2; shift ;;
    --max-frame-s) max_frame_s=$2; shift ;;
    --zoom) zoom=$2; shift ;;
    --no-convert) no_convert=(--no-convert) ;;
    --max-rss-mb) max_rss_mb=$2; shift ;;
    --out) out=$2; shift ;;
    --data) data=$2; shift ;;
    *) echo "bench_peer: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
[[ $points =~ ^[1-9][0-9]*$ ]] || { echo "bench_peer: --points must be a positive integer" >&2; exit 2; }
[[ $seed =~ ^[0-9]+$ ]] || { echo "bench_peer: --seed must be a non-negative integer" >&2; exit 2; }
[[ $frames =~ ^[1-9][0-9]*$ ]] || { echo "bench_peer: --frames must be a positive integer" >&2; exit 2; }
[[ $size =~ ^([1-9][0-9]*)x([1-9][0-9]*)$ ]] || { echo "bench_peer: --size must be WxH" >&2; exit 2; }
width=${BASH_REMATCH[1]}
height=${BASH_REMATCH[2]}
[[ $max_rss_mb =~ ^[0-9]+$ ]] || { echo "bench_peer: --max-rss-mb must be an integer" >&2; exit 2; }

# 10000000 -> 10M, 2500000 -> 2500k: the folder names.
label=$points
if ((points % 1000000 == 0)); then label=$((points / 1000000))M
elif ((points % 1000 == 0)); then label=$((points / 1000))k; fi
out=${out:-$root/out/peer/${label}_${size}}
mkdir -p "$out" "$data"

sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi

# 1. ParaView, Xvfb, numpy.
missing=()
command -v pvbatch >/dev/null || missing+=(paraview python3-paraview)
command -v Xvfb >/dev/null || missing+=(xvfb)
"$python" -c 'import numpy' 2>/dev/null || missing+=(python3-numpy)
if ((${#missing[@]})); then
  echo "bench_peer: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# MPICH back as mpirun and mpicc/mpicxx where OpenMPI took them over.
restore_mpich() {
  local name=$1 want=$2 now
  [[ -x $want ]] || return 0  # no MPICH here: nothing to restore
  now=$(update-alternatives --query "$name" 2>/dev/null | sed -n 's/^Value: //p')
  [[ -z $now || $now == "$want" ]] && return 0
  echo "bench_peer: the $name alternative was $now; setting it back to $want (MPICH)"
  "${sudo_cmd[@]}" update-alternatives --set "$name" "$want"
}
restore_mpich mpirun /usr/bin/mpirun.mpich
restore_mpich mpi /usr/bin/mpicc.mpich

# 2. The dataset (the generator writes FILE.part and renames it when done).
ply=$data/shells_knot_${points}_s${seed}.ply
if [[ ! -s $ply ]]; then
  "$python" "$root/bench/peer/shells_knot.py" --points "$points" --seed "$seed" --output "$ply"
else
  echo "bench_peer: using $ply"
fi

# 3. A display for the GLX context.
xvfb_pid=
tmp=$(mktemp -d)
cleanup() {
  [[ -n $xvfb_pid ]] && kill "$xvfb_pid" 2>/dev/null && wait "$xvfb_pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
start_xvfb() {
  # -displayfd: Xvfb picks a free display and writes its number once it
  # accepts clients, so concurrent runs do not race for one. -noreset: the
  # server stays as it is when its last client leaves (pvbatch opens and
  # closes a probing connection before its real one).
  : >"$tmp/display"
  Xvfb -displayfd 3 -screen 0 "${width}x${height}x24" -nolisten tcp -noreset \
    3>"$tmp/display" 2>>"$out/xvfb.log" &
  xvfb_pid=$!
  for _ in $(seq 100); do
    [[ -s $tmp/display ]] && break
    kill -0 "$xvfb_pid" 2>/dev/null || break
    sleep 0.1
  done
  if [[ ! -s $tmp/display ]]; then
    echo "bench_peer: Xvfb did not start ($out/xvfb.log):" >&2
    tail -n 5 "$out/xvfb.log" >&2
    exit 1
  fi
  export DISPLAY=:$(head -n1 "$tmp/display")
}
own_display=0
if [[ -z ${DISPLAY:-} ]]; then
  own_display=1
  : >"$out/xvfb.log"
  start_xvfb
fi

# 4. One pvbatch a mode, its resident memory watched when --max-rss-mb.
watch_rss() {
  local pid=$1 limit_kib=$(($2 * 1024)) rss
  while kill -0 "$pid" 2>/dev/null; do
    rss=$(sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\).*/\1/p' "/proc/$pid/status" 2>/dev/null || true)
    if [[ -n $rss ]] && ((rss > limit_kib)); then
      echo "bench_peer: pvbatch passed --max-rss-mb $2 (${rss} KiB resident); ending it" >&2
      kill "$pid" 2>/dev/null || true
      return
    fi
    sleep 0.5
  done
}
pv_args=(--ply "$ply" --size "$size" --frames "$frames" --out "$out"
         --gaussian-radius "$gaussian_radius" --max-frame-s "$max_frame_s" --zoom "$zoom")
[[ -n $gaussian_preset ]] && pv_args+=(--gaussian-preset "$gaussian_preset")
pv_args+=("${no_convert[@]}")
jsons=()
status=0
IFS=, read -r -a mode_list <<<"$modes"
for mode in "${mode_list[@]}"; do
  rm -f "$out/paraview_$mode.json"
  if ((own_display)) && ! kill -0 "$xvfb_pid" 2>/dev/null; then
    echo "bench_peer: Xvfb on $DISPLAY has gone; starting another" >&2
    start_xvfb
  fi
  echo "bench_peer: ParaView, $mode, $points points, ${size}, $frames frames (log: $out/pvbatch_$mode.log)"
  pvbatch --force-offscreen-rendering "$root/bench/peer/paraview_points.py" "${pv_args[@]}" \
    --modes "$mode" >"$out/pvbatch_$mode.log" 2>&1 &
  pv_pid=$!
  watch_pid=
  if ((max_rss_mb > 0)); then
    watch_rss "$pv_pid" "$max_rss_mb" &
    watch_pid=$!
  fi
  rc=0
  wait "$pv_pid" || rc=$?
  [[ -n $watch_pid ]] && { kill "$watch_pid" 2>/dev/null || true; wait "$watch_pid" 2>/dev/null || true; }
  grep -E '^paraview_points: (read|paraview version|.*stopping)' "$out/pvbatch_$mode.log" || true
  if ((rc != 0)) || [[ ! -s $out/paraview_$mode.json ]]; then
    echo "bench_peer: pvbatch failed for $mode (exit $rc); the end of its log:" >&2
    grep -v '^ *[0-9]* *0x' "$out/pvbatch_$mode.log" | tail -n 15 >&2
    if ((own_display)) && ! kill -0 "$xvfb_pid" 2>/dev/null; then
      echo "bench_peer: the Xvfb on $DISPLAY had exited ($out/xvfb.log)" >&2
    fi
    status=1
    continue
  fi
  jsons+=("$out/paraview_$mode.json")
done

# 5. The table.
if ((${#jsons[@]})); then
  echo
  "$python" "$root/bench/peer/peer_table.py" "${jsons[@]}" --json "$out/peer.json" --text "$out/peer_table.txt"
  echo "bench_peer: wrote $out/peer.json, $out/peer_table.txt and the images paraview_<mode>.png"
fi
exit $status
