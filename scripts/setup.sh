#!/usr/bin/env bash
# Installs every Debian package drape needs to build, test and run. Idempotent: when all are
# present it only checks and returns. Run as root (or with sudo available) on Debian 12.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libtbb-dev nlohmann-json3-dev libcli11-dev libtinyobjloader-dev
  libassimp-dev libopenvdb-dev libboost-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # drape render / compare: headless OpenGL 3.3 through EGL (Mesa's llvmpipe renders without a GPU),
  # PNG files, H.264 videos, and the plots of tools/plot_compare.py
  libgl-dev libopengl-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libgbm1 libpng-dev
  ffmpeg python3 python3-matplotlib
  # drape view: a GLFW window with a Dear ImGui panel; its test runs under a virtual X server
  libglfw3-dev libimgui-dev xvfb xauth
  # drape-bullet and `drape bench --vs bullet`: the same scenes in Bullet's btSoftBody (3.24)
  libbullet-dev
  # fuzzing (libFuzzer) and sanitizer builds
  clang libclang-rt-14-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} packages present"
fi
