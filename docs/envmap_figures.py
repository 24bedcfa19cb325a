"""Draw docs/envmap_faces.png (the six cube faces, labelled, in the hcross layout) and
docs/envmap_projections.png (the same labelled environment in every projection).

`python docs/envmap_figures.py` from the repository root.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from texbake.envmap.files import pack_cube
from texbake.envmap.image import EnvMap, file_frame
from texbake.envmap.projections import PROJECTIONS
from texbake.io.atomic import OutputSet
from texbake.io.images import draw_text, write_image

HERE = Path(__file__).resolve().parent
SIZE = 160
# Per face (OpenGL's table): its name, and the world axes s (right) and t (down) run along.
FACES = [("+X  px", "-Z", "-Y"), ("-X  nx", "+Z", "-Y"), ("+Y  py", "+X", "+Z"), ("-Y  ny", "+X", "-Z"),
         ("+Z  pz", "+X", "-Y"), ("-Z  nz", "-X", "-Y")]  # fmt: skip
COLORS = [
    (0.85, 0.25, 0.2),
    (0.45, 0.12, 0.1),
    (0.25, 0.75, 0.3),
    (0.1, 0.35, 0.12),
    (0.25, 0.4, 0.9),
    (0.1, 0.15, 0.45),
]


def labelled_cube() -> np.ndarray:
    """(6, S, S, 3) faces: a color per face, a grid, its name in the middle and its s / t axes on the edges."""
    faces = []
    j, i = np.mgrid[0:SIZE, 0:SIZE]
    grid = ((i % 20 == 0) | (j % 20 == 0))[..., None]
    for (name, s_axis, t_axis), color in zip(FACES, COLORS):
        face = np.broadcast_to(np.asarray(color, np.float32), (SIZE, SIZE, 3)) * np.where(grid, 0.8, 1.0)
        face = draw_text(face, [(SIZE // 2 - 36, SIZE // 2 + 8, name)], size=24)
        face = draw_text(
            face, [(SIZE - 44, SIZE // 2 + 36, f"s {s_axis}"), (SIZE // 2 - 16, SIZE - 8, f"t {t_axis}")], size=14
        )
        faces.append(face.astype(np.float32))
    return np.stack(faces)


def main() -> None:
    cube = EnvMap("cube", labelled_cube())
    cross = pack_cube(cube.faces, "hcross")
    panels = []
    for name in PROJECTIONS:
        env = cube.convert(name, 128, file_frame(name))  # as a file of it holds them
        img = pack_cube(env.faces, "hcross") if name == "cube" else np.concatenate(list(env.faces), axis=1)
        img = np.pad(img, ((26, 6), (6, 6), (0, 0)))
        panels.append(draw_text(img, [(6, 18, name)], size=16))

    def row(items: list[np.ndarray]) -> np.ndarray:
        height = max(p.shape[0] for p in items)
        return np.concatenate([np.pad(p, ((0, height - p.shape[0]), (0, 0), (0, 0))) for p in items], axis=1)

    rows = [row(panels[:3]), row(panels[3:])]
    width = max(r.shape[1] for r in rows)
    sheet = np.concatenate([np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0))) for r in rows], axis=0)
    with OutputSet() as outputs:
        write_image(outputs.path(HERE / "envmap_faces.png"), np.clip(cross, 0, 1), pixel_type="uint8")
        write_image(outputs.path(HERE / "envmap_projections.png"), np.clip(sheet, 0, 1), pixel_type="uint8")


if __name__ == "__main__":
    main()
