#!/usr/bin/env bash
# tessera-render --config: a point cloud's look from a TOML file
# (config/points/nbody.toml) draws exactly what the same options given on
# the command line draw, and another image than the defaults (the file was
# read); a later option on the command line overrides the file's; a key
# that names no option is refused with the file named, exit status 1.
#   test_render_config.sh RENDER BUILD SOURCE_DIR OUT_DIR
set -euo pipefail
render=$1 build=$2 source=$3 out=$4
rm -rf "$out"
mkdir -p "$out"
"$build" points:clustered:20000:1 -o "$out/clustered.tess" --leaf-points 2048 >/dev/null
draw() {
  local image=$1
  shift
  "$render" --wall "$source/config/wall_2x2_small.json" --dataset "$out/clustered.tess" --output "$out/$image" "$@" \
    >/dev/null
}
draw config.png --config "$source/config/points/nbody.toml"
draw options.png --splats additive --color-map inferno --scalar-range=-6.5,1 --exposure 0.25
draw defaults.png
draw overridden.png --config "$source/config/points/nbody.toml" --color-map viridis
same() { idiff -fail 0 -failpercent 0 "$out/$1" "$out/$2" >/dev/null; }
same config.png options.png || { echo "FAIL: --config and the same options on the command line differ"; exit 1; }
if same config.png defaults.png; then echo "FAIL: --config drew the defaults' image"; exit 1; fi
if same overridden.png config.png; then echo "FAIL: --color-map after --config did not override it"; exit 1; fi
printf 'colour-map = "inferno"\n' >"$out/bad.toml"
set +e
message=$("$render" --wall "$source/config/wall_2x2_small.json" --dataset "$out/clustered.tess" \
  --config "$out/bad.toml" --output "$out/never.png" 2>&1)
status=$?
set -e
echo "$message"
[[ $status -eq 1 ]] || { echo "FAIL: a bad key exited $status, expected 1"; exit 1; }
grep -q "bad.toml.*colour-map" <<<"$message" || { echo "FAIL: the error names neither the file nor the key"; exit 1; }
[[ ! -e $out/never.png ]] || { echo "FAIL: an image was written despite the bad config"; exit 1; }
echo "ok: --config reads a point cloud's look; the command line overrides it; a bad key is refused"
