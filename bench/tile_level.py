#!/usr/bin/env python3
"""Writes a level NX x NZ times the bundled one, for the farm scaling model (docs/distributed.md).

  bench/tile_level.py NX NZ OUT.json [--lamps all|first]

Copies of the FZK-Haus at a pitch of its probe volume (18 m along x, 16 m along -z), each with
its two lamps (--lamps first: the first copy's alone), on one ground slab under the level's sun
and sky, with one probe volume over them all. Paths are absolute, so OUT.json may live anywhere.
"""
import argparse
import json
import os
import sys

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("nx", type=int)
parser.add_argument("nz", type=int)
parser.add_argument("out")
parser.add_argument("--lamps", choices=("all", "first"), default="all")
a = parser.parse_args()
nx, nz, out, lamps = a.nx, a.nz, a.out, a.lamps
here = os.path.dirname(os.path.abspath(__file__))
level_path = os.path.join(here, "..", "scenes", "level", "level.json")
level = json.load(open(level_path))
pitch_x, pitch_z = 18.0, 16.0

scene = {k: level[k] for k in ("format", "version", "materials", "environment")}
scene["description"] = f"The bundled level tiled {nx} x {nz} (bench/tile_level.py): {nx * nz} copies of the FZK-Haus."
house = next(m for m in level["meshes"] if m["name"] == "fzk_haus")
ground = next(m for m in level["meshes"] if m["name"] == "ground")
meshes = []
for i in range(nx):
    for j in range(nz):
        m = dict(house)
        m["name"] = f"fzk_haus_{i}_{j}"
        m["transform"] = {"translate": [i * pitch_x, 0.0, -j * pitch_z]}
        meshes.append(m)
# The level's slab spans x -14..26 and z -24..14: one slab stretched over every copy.
sx = (40.0 + (nx - 1) * pitch_x) / 40.0
sz = (38.0 + (nz - 1) * pitch_z) / 38.0
g = dict(ground)
g["file"] = os.path.abspath(os.path.join(os.path.dirname(level_path), ground["file"]))
g["transform"] = {"translate": [14.0 * (sx - 1.0), 0.0, 14.0 * (1.0 - sz)], "scale": [sx, 1.0, sz]}
meshes.append(g)
scene["meshes"] = meshes
lights = []
for l in level["lights"]:
    if l["type"] == "directional":
        lights.append(l)
        continue
    for i in range(nx):
        for j in range(nz):
            if lamps == "first" and (i, j) != (0, 0):
                continue
            c = dict(l)
            c["name"] = f"{l['name']}_{i}_{j}"
            c["position"] = [l["position"][0] + i * pitch_x, l["position"][1], l["position"][2] - j * pitch_z]
            lights.append(c)
scene["lights"] = lights
v = level["probe_volumes"][0]
scene["probe_volumes"] = [{"min": [v["min"][0], v["min"][1], v["min"][2] - (nz - 1) * pitch_z],
                           "max": [v["max"][0] + (nx - 1) * pitch_x, v["max"][1], v["max"][2]]}]
with open(out, "w") as f:
    json.dump(scene, f, indent=1)
print(f"{out}: {nx * nz} copies, {len(lights)} lights")
