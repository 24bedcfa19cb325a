"""Write the Cornell box's parts as OBJ files, from the published measurements.

The geometry is the Cornell Program of Computer Graphics' "Cornell Box" data
(millimetres; the box is open toward -z, where the camera stands). Run from
this folder: `python make_cornell.py`. The files are committed; this script
records how they were made. Colors and the light are in cornell.yaml.
"""

import numpy as np

WALLS = {
    "floor": [(552.8, 0, 0), (0, 0, 0), (0, 0, 559.2), (549.6, 0, 559.2)],
    "ceiling": [(556, 548.8, 0), (556, 548.8, 559.2), (0, 548.8, 559.2), (0, 548.8, 0)],
    "back": [(549.6, 0, 559.2), (0, 0, 559.2), (0, 548.8, 559.2), (556, 548.8, 559.2)],
    "green": [(0, 0, 559.2), (0, 0, 0), (0, 548.8, 0), (0, 548.8, 559.2)],
    "red": [(552.8, 0, 0), (549.6, 0, 559.2), (556, 548.8, 559.2), (556, 548.8, 0)],
}
BLOCKS = {
    "short_block": [
        [(130, 165, 65), (82, 165, 225), (240, 165, 272), (290, 165, 114)],
        [(290, 0, 114), (290, 165, 114), (240, 165, 272), (240, 0, 272)],
        [(130, 0, 65), (130, 165, 65), (290, 165, 114), (290, 0, 114)],
        [(82, 0, 225), (82, 165, 225), (130, 165, 65), (130, 0, 65)],
        [(240, 0, 272), (240, 165, 272), (82, 165, 225), (82, 0, 225)],
    ],
    "tall_block": [
        [(423, 330, 247), (265, 330, 296), (314, 330, 456), (472, 330, 406)],
        [(423, 0, 247), (423, 330, 247), (472, 330, 406), (472, 0, 406)],
        [(472, 0, 406), (472, 330, 406), (314, 330, 456), (314, 0, 456)],
        [(314, 0, 456), (314, 330, 456), (265, 330, 296), (265, 0, 296)],
        [(265, 0, 296), (265, 330, 296), (423, 330, 247), (423, 0, 247)],
    ],
}
INSIDE = np.array([278.0, 274.4, 279.6])  # the box's middle


def oriented(quad, toward_inside):
    """The quad wound so its normal points to the box's middle (walls) or away from it (blocks)."""
    q = np.array(quad, dtype=float)
    normal = np.cross(q[1] - q[0], q[2] - q[0])
    to_mid = (INSIDE if toward_inside else q.mean(axis=0) * 2 - block_center) - q.mean(axis=0)
    return q if normal @ to_mid > 0 else q[::-1]


def write(name, quads):
    with open(f"{name}.obj", "w") as f:
        f.write(f"# Cornell box: {name} (mm)\n")
        for q in quads:
            for v in q:
                f.write("v %g %g %g\n" % tuple(v))
        for i in range(len(quads)):
            f.write("f " + " ".join(str(4 * i + k + 1) for k in range(4)) + "\n")


for name, quad in WALLS.items():
    write(name, [oriented(quad, True)])
for name, quads in BLOCKS.items():
    block_center = np.array([v for q in quads for v in q], dtype=float).mean(axis=0)
    write(name, [oriented(q, False) for q in quads])
