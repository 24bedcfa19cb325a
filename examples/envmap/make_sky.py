"""Write sky.exr: a procedural HDR lat-long (2048 x 1024) with a sun, a blue sky and a checkered ground.

The sun is a 0.53-degree disc of radiance 20,000 (an HDR value a naive filter turns into fireflies);
the sky darkens from a pale horizon to a deep blue zenith; the ground is a warm checkerboard whose
squares show the map's orientation. `python make_sky.py [out.exr] [--size H]`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from texbake.envmap.image import from_function
from texbake.io.atomic import OutputSet
from texbake.io.images import write_image

SUN = np.array([0.55, 0.45, 0.70])
SUN /= np.linalg.norm(SUN)


def radiance(d: np.ndarray) -> np.ndarray:
    """(N, 3) radiance by world direction (+Y up)."""
    up = d[:, 1:2]
    zenith, horizon = np.array([0.10, 0.25, 0.80]), np.array([0.85, 0.90, 1.00])
    sky = horizon + (zenith - horizon) * np.sqrt(np.clip(up, 0, 1))
    # Ground: a checkerboard in azimuth and elevation, 16 x 4 cells.
    az = np.arctan2(d[:, 0], d[:, 2])
    el = np.arcsin(np.clip(-d[:, 1], 0, 1))
    check = ((np.floor(az / (np.pi / 8)) + np.floor(el / (np.pi / 8))) % 2)[:, None]
    ground = np.where(check > 0, [0.35, 0.25, 0.15], [0.15, 0.12, 0.10])
    out = np.where(up >= 0, sky, ground)
    # The sun: a disc of 0.265 degrees radius, and a soft glow around it.
    cos = d @ SUN
    out = out + 20000.0 * (cos > np.cos(np.radians(0.265)))[:, None] * np.array([1.0, 0.95, 0.85])
    return out + 2.0 * np.exp((cos - 1) * 200)[:, None] * np.array([1.0, 0.9, 0.7])


def main() -> None:
    out = (
        Path(sys.argv[1])
        if len(sys.argv) > 1 and not sys.argv[1].startswith("--")
        else Path(__file__).with_name("sky.exr")
    )
    size = int(sys.argv[sys.argv.index("--size") + 1]) if "--size" in sys.argv else 1024
    # 2 x 2 samples per texel, so the sun's disc is antialiased.
    env = from_function("latlong", size * 2, radiance).convert("latlong", size)
    with OutputSet() as outputs:
        write_image(
            outputs.path(out),
            env.faces[0],
            pixel_type="float",
            compression="zip",
            colorspace="lin_rec709",
            metadata={"texbake:projection": "latlong"},
        )
    print(out)


if __name__ == "__main__":
    main()
