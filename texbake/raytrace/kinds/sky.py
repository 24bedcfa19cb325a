"""The sky: radiance from every direction (constant, a gradient or an HDR image), importance-sampled."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from texbake.config.base import Direction
from texbake.config.envmaps import LayoutName, ProjectionName
from texbake.config.inputs import EnvPath
from texbake.config.lights import Animated, Color
from texbake.raytrace.lights import (
    LightSample,
    environment_light,
    unit,
)


class SkyLight(Animated):
    """Light from every direction: a constant color, a gradient, or an HDR latitude-longitude image."""

    type: Literal["sky"]
    """Light type."""

    color: Color = (1.0, 1.0, 1.0)
    """Constant radiance (or, with `horizon`, the zenith's), linear RGB, W/(m^2 sr)."""

    horizon: Color | None = None
    """Radiance at the horizon: the sky blends from it to `color` at the zenith."""

    ground: Color | None = None
    """Radiance below the horizon (default: the horizon's, or the constant color)."""

    image: EnvPath | None = None
    """HDR environment image (EXR/HDR) in any projection, importance-sampled; overrides the colors."""

    projection: ProjectionName | None = None
    """The image's projection (default: from its metadata or aspect ratio, as `texbake envmap` reads it)."""

    layout: LayoutName | None = None
    """Cube layout of a one-image cube (default: from the aspect ratio)."""

    colorspace: str | None = None
    """Color space of the image (default: linear for float files)."""

    strength: float = Field(default=1.0, ge=0)
    """Multiplies the sky's radiance."""

    up: Direction = (0.0, 1.0, 0.0)
    """The zenith direction."""

    rotation: float = 0.0
    """Turns the image about `up`, degrees: a direction d reads the unturned image at d turned by
    +rotation about `up` (right-hand rule)."""

    latlong: Literal["khronos", "oiio"] | None = None
    """A lat-long image's orientation: `khronos` (+X at the center, as Blender's world and glTF's IBL
    tools read it) or `oiio` (+Z at the center, as OIIO, RenderMan, Filament and Godot read it); default: the
    job's target's (docs/targets.md)."""


class Sky:
    """A sky light: radiance by direction, and importance sampling for HDR images.

    An image is any environment projection (texbake.envmap), placed with its pole on `up` and turned
    `rotation` degrees about it; lat-long images in the `latlong` orientation. Importance sampling runs
    on a lat-long of the image (the image itself when it is one) by luminance x sin(theta).
    """

    def __init__(
        self, spec: SkyLight, base_dir: Path = Path("."), working: str = "lin_rec709", ocio: str | None = None
    ) -> None:
        self.spec = spec
        self.up = unit(spec.up)
        self.env = None
        if spec.image is not None:
            from texbake.envmap.tasks import load

            layout = None if spec.layout == "faces" else spec.layout
            env = load(
                str(base_dir / spec.image),
                spec.projection,
                layout,
                tuple(self.up),
                spec.rotation,
                "opengl",
                spec.colorspace,
                ocio,
                working,
                spec.latlong or "khronos",
            )
            self.env = env
            latlong = (
                env.cell_centered() if env.projection == "latlong" else env.convert("latlong", max(2 * env.size, 32))
            )
            self.image = latlong.faces[0][..., :3].astype(np.float64)
            if self.image.shape[2] < 3:
                self.image = np.repeat(self.image[..., :1], 3, axis=2)
            self.latlong = latlong
            h, w, _ = self.image.shape
            theta = (np.arange(h) + 0.5) / h * np.pi
            lum = self.image @ np.array([0.2126, 0.7152, 0.0722])
            weight = np.maximum(lum, 0.0) * np.sin(theta)[:, None] + 1e-12
            self.row_cdf = np.cumsum(weight.sum(axis=1))
            self.row_cdf /= self.row_cdf[-1]
            self.col_cdf = np.cumsum(weight, axis=1)
            self.col_cdf /= self.col_cdf[:, -1:]
            self.pdf_uv = weight / weight.sum() * (w * h)  # density over the unit (s, t) square

    @property
    def sampled_directly(self) -> bool:
        """HDR images are light-sampled; constant and gradient skies are found by bounce rays."""
        return self.env is not None

    def radiance(self, d: np.ndarray) -> np.ndarray:
        """(N, 3) radiance arriving from unit directions d (N, 3)."""
        s = self.spec
        if self.env is not None:
            values = self.env.lookup(d).astype(np.float64)
            return (values if values.shape[1] >= 3 else np.repeat(values[:, :1], 3, axis=1))[:, :3] * s.strength
        zenith = np.asarray(s.color, np.float64)
        if s.horizon is None and s.ground is None:
            return np.broadcast_to(zenith * s.strength, (len(d), 3)).copy()
        horizon = np.asarray(s.horizon if s.horizon is not None else s.color, np.float64)
        ground = np.asarray(s.ground if s.ground is not None else horizon, np.float64)
        up = (d @ self.up)[:, None]
        sky = horizon + (zenith - horizon) * np.clip(up, 0, 1)
        return np.where(up >= 0, sky, ground) * s.strength

    def sample(self, x: np.ndarray, n: np.ndarray, u: np.ndarray) -> LightSample:
        """Importance-sample the image by luminance x sin(theta); E = L cos / pdf."""
        from texbake.envmap.projections import PROJECTIONS, to_world

        assert self.env is not None
        h, w, _ = self.image.shape
        row = np.minimum(np.searchsorted(self.row_cdf, u[:, 0], side="right"), h - 1)
        col = _search_rows(self.col_cdf, row, u[:, 1])
        # Where u fell inside the chosen row and column is again uniform: the sub-texel position.
        lo_r = np.where(row > 0, self.row_cdf[row - 1], 0.0)
        fr = np.clip((u[:, 0] - lo_r) / np.maximum(self.row_cdf[row] - lo_r, 1e-300), 0, 1)
        lo_c = np.where(col > 0, self.col_cdf[row, col - 1], 0.0)
        fc = np.clip((u[:, 1] - lo_c) / np.maximum(self.col_cdf[row, col] - lo_c, 1e-300), 0, 1)
        t = (row + fr) / h
        canonical, _ = to_world(PROJECTIONS["latlong"], np.zeros(len(u), np.int64), (col + fc) / w, t)
        wi = canonical @ self.latlong.frame  # canonical -> world
        sin_t = np.sin(t * np.pi)
        pdf = self.pdf_uv[row, col] / (2 * np.pi**2 * np.maximum(sin_t, 1e-12))
        cos_x = np.maximum((n * wi).sum(axis=1), 0.0)
        e = self.image[row, col] * self.spec.strength * (cos_x / pdf)[:, None]
        return LightSample(wi, np.full(len(x), np.inf), e)


def _search_rows(cdf: np.ndarray, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
    """searchsorted(cdf[r], value) for many (r, value) pairs at once."""
    h, w = cdf.shape
    flat = (cdf + np.arange(h)[:, None]).ravel()  # rows made disjoint: row r spans (r, r + 1]
    idx = np.searchsorted(flat, rows + values, side="right") - rows * w
    return np.clip(idx, 0, w - 1)


environment_light("sky", SkyLight, Sky)
