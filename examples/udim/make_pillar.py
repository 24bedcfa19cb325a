"""Write pillar.obj: a fluted stone pillar whose UVs span four UDIM tiles, as a texture artist lays out a
hero asset: the shaft unrolled over tiles 1001 and 1002 (half the circumference each), the top and the
bottom caps in tiles 1011 and 1012. Run from this folder: `python make_pillar.py`. The file is committed;
this script records how it was made.
"""

import numpy as np

SEGMENTS, RINGS = 96, 48  # around, along the shaft
RADIUS, HEIGHT, FLUTES = 0.25, 0.8, 12  # half the girth (one tile wide) about the height: square texels


def main() -> None:
    lines = ["# texbake UDIM example: a fluted pillar over tiles 1001, 1002 (shaft), 1011 (top), 1012 (bottom)"]
    vertices, uvs, faces = [], [], []

    def vertex(p, uv):
        vertices.append(p)
        uvs.append(uv)
        return len(vertices)  # OBJ indices start at 1

    def in_tile(tile_u: int, share: float) -> float:
        """u of a point `share` of the way across tile column `tile_u`, inset by 0.02 (the margins' room)."""
        return tile_u + 0.02 + 0.96 * share

    # The shaft: columns 0..SEGMENTS around (the seam column doubled), half of them in each of two tiles;
    # the column at the tile border is doubled too (its "end" copy closes tile 1001), so no face spans both.
    half = SEGMENTS // 2
    grid = {}
    for j in range(RINGS + 1):
        v = 0.02 + 0.96 * j / RINGS
        for i in range(SEGMENTS + 1):
            a = 2 * np.pi * i / SEGMENTS
            r = RADIUS * (1 - 0.04 * np.cos(FLUTES * a) ** 8)  # shallow flutes
            p = (r * np.cos(a), HEIGHT * j / RINGS, r * np.sin(a))
            tile_u, share = (0, i / half) if i < half else (1, (i - half) / half)
            grid[i, j] = vertex(p, (in_tile(tile_u, share), v))
            if i == half:
                grid["end", j] = vertex(p, (in_tile(0, 1.0), v))
    for j in range(RINGS):
        for i in range(SEGMENTS):
            right = ("end", j) if i + 1 == half else (i + 1, j)
            right_up = ("end", j + 1) if i + 1 == half else (i + 1, j + 1)
            a, b, c, d = grid[i, j], grid[right], grid[right_up], grid[i, j + 1]
            faces += [(a, d, c), (a, c, b)]
    # The caps: fans in tiles 1011 (top) and 1012 (bottom).
    for y, tile_u, flip in ((HEIGHT, 0.0, False), (0.0, 1.0, True)):
        center = vertex((0.0, y, 0.0), (tile_u + 0.5, 1.5))
        ring = []
        for i in range(SEGMENTS):
            a = 2 * np.pi * i / SEGMENTS
            r = RADIUS * (1 - 0.04 * np.cos(FLUTES * a) ** 8)
            ring.append(
                vertex((r * np.cos(a), y, r * np.sin(a)), (tile_u + 0.5 + 0.45 * np.cos(a), 1.5 + 0.45 * np.sin(a)))
            )
        for i in range(SEGMENTS):
            a, b = ring[i], ring[(i + 1) % SEGMENTS]
            faces.append((center, a, b) if flip else (center, b, a))
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in uvs]
    lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in faces]
    with open("pillar.obj", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
