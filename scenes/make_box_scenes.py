#!/usr/bin/env python3
"""Writes the box-built OBJ meshes of the bundled scenes (furnace, two_rooms, courtyard,
level ground). Run from this folder; the OBJs are committed, this script records how they
were made. Every solid is a closed axis-aligned box with outward-facing (counter-clockwise)
faces, so a probe inside a wall sees back faces; the furnace box alone faces inwards."""

def box_faces(lo, hi, inward=False):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
         (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    # Quads wound counter-clockwise seen from outside.
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 4, 7, 3), (1, 2, 6, 5), (0, 1, 5, 4), (3, 7, 6, 2)]
    if inward:
        quads = [tuple(reversed(q)) for q in quads]
    return v, quads


class Obj:
    def __init__(self, header):
        self.lines = ["# " + header, "# written by scenes/make_box_scenes.py"]
        self.count = 0

    def box(self, name, lo, hi, material="default", inward=False):
        v, quads = box_faces(lo, hi, inward)
        self.lines.append(f"o {name}")
        self.lines.append(f"usemtl {material}")
        for p in v:
            self.lines.append("v %g %g %g" % p)
        for q in quads:
            self.lines.append("f " + " ".join(str(self.count + i + 1) for i in q))
        self.count += 8

    def write(self, path):
        with open(path, "w") as f:
            f.write("\n".join(self.lines) + "\n")


# A closed 2 m cube facing inwards: every ray from inside hits a front face.
furnace = Obj("furnace box: closed 2 m cube, faces inward")
furnace.box("box", (-1, -1, -1), (1, 1, 1), inward=True)
furnace.write("furnace/box.obj")

# Two 4 m x 3 m x 4 m rooms side by side (x in [0, 4] and [4.1, 8.1]) joined by a doorway
# 1 m wide and 2 m tall in a 10 cm wall; walls, floor and ceiling are 20 cm solids.
rooms = Obj("two rooms joined by a doorway in a 10 cm wall")
t = 0.2
rooms.box("floor", (-t, -t, -t), (8.1 + t, 0, 4 + t))
rooms.box("ceiling", (-t, 3, -t), (8.1 + t, 3 + t, 4 + t))
rooms.box("wall_west", (-t, 0, -t), (0, 3, 4 + t))
rooms.box("wall_east", (8.1, 0, -t), (8.1 + t, 3, 4 + t))
rooms.box("wall_north", (0, 0, -t), (8.1, 3, 0))
rooms.box("wall_south", (0, 0, 4), (8.1, 3, 4 + t))
rooms.box("divider_a", (4.0, 0, 0), (4.1, 3, 1.5))
rooms.box("divider_b", (4.0, 0, 2.5), (4.1, 3, 4))
rooms.box("lintel", (4.0, 2, 1.5), (4.1, 3, 2.5))
rooms.write("two_rooms/two_rooms.obj")

# An open courtyard: a 24 m ground slab and four 6 m walls around a 12 m yard, with a 3 m
# gap in the south wall.
yard = Obj("open courtyard")
yard.box("ground", (-12, -0.5, -12), (12, 0, 12), "ground")
yard.box("wall_north", (-6.5, 0, -6.5), (6.5, 6, -6), "wall")
yard.box("wall_west", (-6.5, 0, -6), (-6, 6, 6.5), "wall")
yard.box("wall_east", (6, 0, -6), (6.5, 6, 6.5), "wall")
yard.box("wall_south_a", (-6, 0, 6), (-1.5, 6, 6.5), "wall")
yard.box("wall_south_b", (1.5, 0, 6), (6, 6, 6.5), "wall")
yard.write("courtyard/courtyard.obj")

# The ground under the level's house: a 40 m slab.
ground = Obj("ground slab for the level")
ground.box("ground", (-14, -1.3, -24), (26, -1.0, 14), "ground")
ground.write("level/ground.obj")
