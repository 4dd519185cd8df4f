#!/usr/bin/env bash
# Installs the Debian 12 packages nimbus builds, tests and runs with. Idempotent: packages
# already present are not fetched again, and apt-get is not called at all when nothing is
# missing. Run as root (or with sudo available).
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # the six named dependencies (see docs/build.md for the pitfalls these extras answer)
  libopenvdb-dev libboost-iostreams-dev
  libembree-dev
  libglm-dev
  libglfw3-dev
  libopenimageio-dev openimageio-tools libopencv-core-dev libopenexr-dev
  libvtk9-dev libopenmpi-dev
  # distributed bakes (mpirun; docs/distributed.md)
  openmpi-bin
  # clang and its libFuzzer runtime for the probe-file fuzzer (tests/fuzz); clang also builds
  # the runtime alone
  clang-14 libclang-rt-14-dev
  # the runtime cross-compiled for aarch64 and its tests run under qemu (docs/build.md)
  g++-aarch64-linux-gnu qemu-user
  # the supporting libraries
  libtbb-dev libassimp-dev libcli11-dev nlohmann-json3-dev libgtest-dev libbenchmark-dev
  # headless windows for the GLFW/VTK tests (Mesa llvmpipe under Xvfb)
  xvfb xauth libgl1-mesa-dri
  # Data the bundled scenes and tests use: CC0 HDR environments (the default environment, the
  # courtyard scene, the accuracy tests) and the KIT FZK-Haus IFC (the bundled level)
  blender-data assimp-testmodels
  # checks scenes/scene.schema.json against the bundled scenes
  python3 python3-jsonschema
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
