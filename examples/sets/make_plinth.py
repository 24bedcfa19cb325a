"""Write plinth.obj and plinth.mtl: a fluted stone column with bronze caps, as a texture artist lays out a
hero asset with two texture sets (Substance Painter's): `stone`, the shaft unrolled over UDIM tiles 1001
and 1002 (half the girth each), and `bronze`, both caps side by side in tile 1001 of their own set (over
the stone's UVs, so the sets cannot share one image). Run from this folder: `python make_plinth.py`. The
files are committed; this script records how they were made.
"""

import numpy as np

SEGMENTS, RINGS = 96, 48  # around, along the shaft
RADIUS, HEIGHT, FLUTES = 0.25, 0.8, 12  # half the girth (one tile wide) about the height: square texels


def radius(a: float) -> float:
    """The shaft's radius at angle `a`: shallow flutes."""
    return RADIUS * (1 - 0.04 * np.cos(FLUTES * a) ** 8)


def main() -> None:
    vertices, uvs = [], []
    faces = {"stone": [], "bronze": []}

    def vertex(p, uv):
        vertices.append(p)
        uvs.append(uv)
        return len(vertices)  # OBJ indices start at 1

    # The shaft: columns 0..SEGMENTS around, half in each of tiles 1001 and 1002 (the border column doubled,
    # so no face spans both), inset by 0.02 (the margins' room).
    half = SEGMENTS // 2
    grid = {}
    for j in range(RINGS + 1):
        v = 0.02 + 0.96 * j / RINGS
        for i in range(SEGMENTS + 1):
            a = 2 * np.pi * i / SEGMENTS
            p = (radius(a) * np.cos(a), HEIGHT * j / RINGS, radius(a) * np.sin(a))
            tile_u, share = (0, i / half) if i < half else (1, (i - half) / half)
            grid[i, j] = vertex(p, (tile_u + 0.02 + 0.96 * share, v))
            if i == half:
                grid["end", j] = vertex(p, (0.98, v))
    for j in range(RINGS):
        for i in range(SEGMENTS):
            right = ("end", j) if i + 1 == half else (i + 1, j)
            right_up = ("end", j + 1) if i + 1 == half else (i + 1, j + 1)
            a, b, c, d = grid[i, j], grid[right], grid[right_up], grid[i, j + 1]
            faces["stone"] += [(a, d, c), (a, c, b)]
    # The caps: discs a little wider than the shaft, side by side in the bronze set's tile 1001.
    for y, center_u, flip in ((HEIGHT, 0.25, False), (0.0, 0.75, True)):
        center = vertex((0.0, y, 0.0), (center_u, 0.5))
        ring = []
        for i in range(SEGMENTS):
            a = 2 * np.pi * i / SEGMENTS
            r = 1.15 * RADIUS
            ring.append(
                vertex((r * np.cos(a), y, r * np.sin(a)), (center_u + 0.23 * np.cos(a), 0.5 + 0.23 * np.sin(a)))
            )
        for i in range(SEGMENTS):
            a, b = ring[i], ring[(i + 1) % SEGMENTS]
            faces["bronze"].append((center, a, b) if flip else (center, b, a))
    lines = [
        "# texbake texture-set example: a stone shaft over UDIM tiles 1001, 1002 and bronze caps",
        "mtllib plinth.mtl",
    ]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in uvs]
    for material, triangles in faces.items():
        lines += [f"usemtl {material}"] + [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in triangles]
    with open("plinth.obj", "w") as f:
        f.write("\n".join(lines) + "\n")
    with open("plinth.mtl", "w") as f:
        f.write("newmtl stone\nKd 0.8 0.78 0.72\n\nnewmtl bronze\nKd 0.55 0.36 0.18\n")


if __name__ == "__main__":
    main()
