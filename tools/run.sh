#!/usr/bin/env bash
# The main job on the bundled default input, on a fresh Debian 12 machine as root:
# installs what is missing, builds build/bin/nimbus, and runs it.
#
# Until the probe bake lands (issue 4), the main job projects the bundled default
# environment — Blender's CC0 "courtyard" HDR (Debian's blender-data, installed by
# tools/setup-debian.sh) — onto order-3 SH and prints the coefficients and the irradiance
# they imply along the six axes.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup-debian.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --target nimbus

env_image=/usr/share/blender/datafiles/studiolights/world/courtyard.exr
echo "+ build/bin/nimbus sh project $env_image --order 3"
build/bin/nimbus sh project "$env_image" --order 3
