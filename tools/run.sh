#!/usr/bin/env bash
# The main job on the bundled default scene, on a fresh Debian 12 machine as root: installs
# what is missing, builds build/bin/nimbus, and bakes the bundled level — the KIT FZK-Haus
# under a clear sky and sun, with two lamps inside (scenes/level/level.json) — at 0.75 m with
# finer levels where its measured error is above 10%, within the probes of a 0.5 m lattice,
# into out/level.nprobe, with the same field as OpenVDB grids (out/level.vdb), for ParaView
# (out/level.vtp) and the bake report (out/level.report.json).
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup-debian.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --target nimbus

mkdir -p out
echo "+ build/bin/nimbus bake scenes/level/level.json -o out/level.nprobe --spacing 0.75 --sparse --target-error 0.1 --max-probes 17280 --vdb out/level.vdb --vtk out/level.vtp --report out/level.report.json"
build/bin/nimbus bake scenes/level/level.json -o out/level.nprobe --spacing 0.75 --sparse \
  --target-error 0.1 --max-probes 17280 \
  --vdb out/level.vdb --vtk out/level.vtp --report out/level.report.json
