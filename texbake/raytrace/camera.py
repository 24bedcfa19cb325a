"""Cameras: orthographic and perspective look-at cameras generating one ray batch per image.

Image conventions: pixel (i, j) is column i from the left, row j from the top; its samples sit on a
stratified s x s grid inside it. The camera looks along `target - position` with `up` projected to
the image's vertical; x grows to the right of the view, y up.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba
import numpy as np

from texbake.errors import ConfigError


@dataclass(frozen=True)
class Camera:
    """A look-at camera.

    Attributes
    ----------
    position, target, up : (3,) world points and direction
    projection : `orthographic` or `perspective`
    extent : half the view's height in world units (orthographic)
    fov : vertical field of view in degrees (perspective)
    aspect : width over height of the image
    """

    position: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    projection: str = "orthographic"
    extent: float = 1.0
    fov: float = 40.0
    aspect: float = 1.0

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors of the view."""
        forward = np.asarray(self.target, np.float64) - np.asarray(self.position, np.float64)
        if np.linalg.norm(forward) < 1e-12:
            raise ConfigError("camera: position and target are the same point")
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, np.asarray(self.up, np.float64))
        if np.linalg.norm(right) < 1e-9:
            raise ConfigError("camera: up is parallel to the view direction")
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def rays(
        self, width: int, height: int, supersample: int = 1, pixels: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Origins and unit directions, (N * s^2, 3) float32 each: every pixel row by row (or only `pixels`,
        flat indices row * W + column), each pixel's s x s samples together."""
        right, up, forward = self.basis()
        x, y = _image_plane(width, height, supersample)
        if pixels is not None:
            s2 = supersample * supersample
            pick = (np.asarray(pixels, np.int64)[:, None] * s2 + np.arange(s2)).ravel()
            x, y = x[pick], y[pick]
        x = x * self.aspect
        n = len(x)
        if self.projection == "orthographic":
            return _orthographic_rays(
                x, y, np.asarray(self.position, np.float64), right * self.extent, up * self.extent, forward
            )
        else:
            t = np.tan(np.radians(self.fov) / 2)
            d = forward + (x[:, None] * right + y[:, None] * up) * t
            directions = d / np.linalg.norm(d, axis=1, keepdims=True)
            origins = np.broadcast_to(np.asarray(self.position, np.float64), (n, 3))
        return np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(directions, np.float32)

    def pixel_size(self, height: int, distance: np.ndarray | float = 1.0) -> np.ndarray | float:
        """World size of one pixel at `distance` along the view (the rays' footprint, for texture filtering)."""
        if self.projection == "orthographic":
            return 2 * self.extent / height + 0 * np.asarray(distance)
        return 2 * np.tan(np.radians(self.fov) / 2) * np.asarray(distance) / height


@functools.lru_cache(maxsize=8)
def _image_plane(width: int, height: int, s: int) -> tuple[np.ndarray, np.ndarray]:
    """Sample positions on the image plane in [-1, 1]: x right, y up, pixel-major then s x s samples."""
    j, i, b, a = np.meshgrid(np.arange(height), np.arange(width), np.arange(s), np.arange(s), indexing="ij")
    x = ((i + (a + 0.5) / s) / width * 2 - 1).ravel()
    y = (1 - (j + (b + 0.5) / s) / height * 2).ravel()
    x.flags.writeable = y.flags.writeable = False
    return x, y


@numba.njit(cache=True)
def _orthographic_rays(x, y, position, right, up, forward):
    """(N, 3) float32 origins on the image plane (position + x right + y up) and the shared direction.

    Sequential: a frame's 262k rays take a millisecond, and a parallel kernel would compile 0.3 s longer."""
    n = x.shape[0]
    origins = np.empty((n, 3), np.float32)
    directions = np.empty((n, 3), np.float32)
    for i in range(n):
        for k in range(3):
            origins[i, k] = position[k] + x[i] * right[k] + y[i] * up[k]
            directions[i, k] = forward[k]
    return origins, directions
