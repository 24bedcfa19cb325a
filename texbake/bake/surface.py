"""The Surface: one row per covered texel, the spine every baker reads."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class FaceData:
    """What a Surface's texels read through their face: per-face arrays (F rows), never sliced.

    Attributes
    ----------
    dposition : (F, 6) float
        Position change per texel step, (dP/dx, dP/dy): x one texel right, y one texel down.
    input_uv : (F, 3, 2) float or None
        The mesh's own UVs at each face's corners (the layout's corner order), if it has any.
    input_duv : (F, 4) float or None
        Their change per texel step (du/dx, dv/dx, du/dy, dv/dy).
    corners : (F, 3) int or None
        The mesh vertex at each face's corners, in the order `bary` weighs them.
    dbary : (F, 4) float or None
        Change of the barycentrics of corners 1 and 2 per texel step (db1/dx, db2/dx, db1/dy, db2/dy):
        where a texel's footprint lies on its face (light maps jitter their paths' starts over it).
    """

    dposition: np.ndarray
    input_uv: np.ndarray | None = None
    input_duv: np.ndarray | None = None
    corners: np.ndarray | None = None
    dbary: np.ndarray | None = None


@dataclass(frozen=True)
class Surface:
    """Per-texel samples of a mesh in its UV layout, all arrays of length N.

    Attributes
    ----------
    width, height : int
        Size of the target map in texels.
    pixel : (N, 2) int32
        (column, row) of each texel; row 0 is the top row of the image.
    face : (N,) int32
        Mesh face the texel center falls in.
    bary : (N, 3) float32
        Barycentric coordinates of the texel center in that face (sum to 1).
    position : (N, 3) float32
        World-space position (the mesh as its `transform` places it; the file's coordinates when unplaced).
    normal : (N, 3) float32
        Interpolated, normalized vertex normal, world space.
    faces : FaceData or None
        Per-face footprints and input UVs, read per texel through `dposition`, `input_uv`, `input_duv`.
    """

    width: int
    height: int
    pixel: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    faces: FaceData | None = None

    def __post_init__(self) -> None:
        n = len(self.pixel)
        for f in self._array_fields():
            value = getattr(self, f)
            if len(value) != n:
                raise ValueError(f"Surface.{f} has {len(value)} rows, pixel has {n}")

    @classmethod
    def _array_fields(cls) -> list[str]:
        return [f.name for f in fields(cls) if f.name not in ("width", "height", "faces")]

    def __len__(self) -> int:
        return len(self.pixel)

    def __getitem__(self, index: slice | np.ndarray) -> Surface:
        """Rows selected by a slice, a boolean mask or an index array; every field together."""
        return Surface(
            width=self.width,
            height=self.height,
            faces=self.faces,
            **{f: getattr(self, f)[index] for f in self._array_fields()},
        )

    def chunks(self, size: int) -> Iterator[Surface]:
        """Consecutive pieces of at most `size` rows (views, no copies)."""
        for start in range(0, len(self), size):
            yield self[start : start + size]

    @property
    def uv(self) -> np.ndarray:
        """(N, 2) float32: UV of each texel center, ((i + 0.5) / W, 1 - (j + 0.5) / H); computed on use."""
        uv = np.empty((len(self), 2), dtype=np.float32)
        uv[:, 0] = (self.pixel[:, 0] + 0.5) / self.width
        uv[:, 1] = 1.0 - (self.pixel[:, 1] + 0.5) / self.height
        return uv

    @property
    def dposition(self) -> np.ndarray:
        """(N, 6): each texel's position change per texel step (dP/dx, dP/dy), from its face."""
        assert self.faces is not None, "a Surface from bake.rasterize carries its faces' footprints"
        return self.faces.dposition[self.face]

    @property
    def input_uv(self) -> np.ndarray | None:
        """(N, 2): the mesh's own UVs at each texel center, or None when it has none."""
        if self.faces is None or self.faces.input_uv is None:
            return None
        return (self.bary[:, :, None] * self.faces.input_uv[self.face]).sum(axis=1)

    @property
    def input_duv(self) -> np.ndarray | None:
        """(N, 4): their change per texel step (du/dx, dv/dx, du/dy, dv/dy), or None."""
        if self.faces is None or self.faces.input_duv is None:
            return None
        return self.faces.input_duv[self.face]

    @property
    def linear_index(self) -> np.ndarray:
        """(N,) int64: row * width + column, the texel's index in a flat image."""
        return self.pixel[:, 1].astype(np.int64) * self.width + self.pixel[:, 0]

    @property
    def mask(self) -> np.ndarray:
        """(H, W) bool: which texels are covered."""
        out = np.zeros(self.height * self.width, dtype=bool)
        out[self.linear_index] = True
        return out.reshape(self.height, self.width)

    def to_image(self, values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Scatter per-texel values into an image.

        Parameters
        ----------
        values : (N, C) array
        fill : float
            Value of uncovered texels.

        Returns
        -------
        (H, W, C) float32
        """
        values = np.asarray(values, dtype=np.float32).reshape(len(self), -1)
        image = np.full((self.height * self.width, values.shape[1]), fill, dtype=np.float32)
        image[self.linear_index] = values
        return image.reshape(self.height, self.width, values.shape[1])
