#!/usr/bin/env bash
# Installs the Debian 12 packages Tessera builds and runs with. Idempotent:
# when every package is already present it installs nothing and exits at once.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  mpich libmpich-dev                        # process start and frame sync
  libboost-dev libboost-system-dev          # camera and thumbnail sockets (Asio)
  libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri   # headless OpenGL 4.5 (llvmpipe)
  libglfw3-dev libx11-dev xvfb xauth xdotool  # windows on real screens; Xvfb, key presses, screen reads for tests
  libglm-dev                                # math
  libopenimageio-dev openimageio-tools fonts-dejavu-core  # images, image error, labels
  libmeshoptimizer-dev libzstd-dev liblz4-dev libxxhash-dev  # simplification, codecs, checksums
  libcli11-dev nlohmann-json3-dev           # command lines and configuration
  libembree-dev                             # ray-traced tiles (Embree 3.13; pulls in TBB)
  libssl-dev                                # shared secrets: HMAC-SHA256 and nonces (auth/)
  libhdf5-dev                               # n-body snapshots (HDF5 1.10, input/hdf5_point_source.cpp)
  libgtest-dev libgmock-dev libbenchmark-dev python3  # tests and benchmarks
  iproute2                                  # ss: the fault tests cut a link (test_faults_server_death.py)
  python3-matplotlib                        # benchmark plots (scripts/bench_quality.sh)
  clang libclang-rt-14-dev                  # fuzz targets with libFuzzer (scripts/fuzz.sh)
  clang-format                              # the code's layout (.clang-format, scripts/format.sh)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "setup: installing ${#missing[@]} missing packages: ${missing[*]}"
sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
