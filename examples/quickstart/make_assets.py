"""Regenerate the quickstart's small assets: crate.obj (a box with flat faces) and wood.png.

Run from this folder: `python make_assets.py`. The files are committed; this
script records how they were made.
"""

import numpy as np
import OpenImageIO as oiio

# crate.obj: a 1 x 1 x 1 box, 4 vertices per face so each face has its own normal.
corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
quads = [  # CCW seen from outside, with the face normal
    ([0, 1, 3, 2], (-1, 0, 0)),
    ([4, 6, 7, 5], (1, 0, 0)),
    ([0, 4, 5, 1], (0, -1, 0)),
    ([2, 3, 7, 6], (0, 1, 0)),
    ([0, 2, 6, 4], (0, 0, -1)),
    ([1, 5, 7, 3], (0, 0, 1)),
]
with open("crate.obj", "w") as f:
    f.write("# quickstart crate: unit box, flat-shaded\n")
    for quad, _ in quads:
        for c in quad:
            f.write("v %g %g %g\n" % tuple(corners[c]))
    for _, n in quads:
        f.write("vn %d %d %d\n" % n)
    for i in range(6):
        a, b, c, d = (4 * i + k + 1 for k in range(4))
        f.write(f"f {a}//{i + 1} {b}//{i + 1} {c}//{i + 1} {d}//{i + 1}\n")

# wood.png: 256 x 256 rings with a little waviness, sRGB-encoded.
size = 256
y, x = np.mgrid[0:size, 0:size] / size
r = np.hypot(x - 0.2, (y - 0.5) * 0.25) * 18 + 0.6 * np.sin(y * 23.0) + 0.3 * np.sin(x * 61.0 + y * 7.0)
t = (np.sin(r * 2 * np.pi) * 0.5 + 0.5) ** 3
light, dark = np.array([0.80, 0.58, 0.36]), np.array([0.45, 0.27, 0.13])
rgb = (light * (1 - t)[..., None] + dark * t[..., None]).astype(np.float32)
out = oiio.ImageOutput.create("wood.png")
out.open("wood.png", oiio.ImageSpec(size, size, 3, "uint8"))
out.write_image(rgb)
out.close()
