#!/usr/bin/env bash
# Installs every Debian 12 package the project needs (only those missing), then configures and
# builds it (Release, warnings on) into ${BUILD_DIR:-build}. Safe to run again.
#   Usage: scripts/setup.sh [extra CMake arguments]
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  cmake ninja-build g++ ccache pkg-config
  libeigen3-dev libceres-dev libopencv-dev libopencv-contrib-dev libopenmesh-dev
  nlohmann-json3-dev libtomlplusplus-dev libspdlog-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev libxml2-dev libtinygltf-dev
  libmujoco-dev libqhull-dev
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done
if ((${#missing[@]} > 0)); then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  echo "setup: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" > /dev/null
fi

build_dir=${BUILD_DIR:-build}
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" > /dev/null
cmake --build "$build_dir" -j "$(nproc)"
echo "setup: built into $build_dir"
