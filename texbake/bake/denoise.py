"""Optional light-map denoising with Intel Open Image Denoise (PyPI `pyoidn`, extra `texbake[denoise]`)."""

from __future__ import annotations

import numpy as np

from texbake.bake.padding import dilate
from texbake.bake.surface import Surface
from texbake.errors import JobError

# Texels of padding given to the denoiser so chart edges do not see the black background.
GUARD = 8


def denoise_lightmap(values: np.ndarray, surface: Surface, valid: np.ndarray) -> np.ndarray:
    """OIDN's RTLightmap filter on (N, 3) HDR irradiance laid out in the Surface's image.

    OIDN's light-map filter takes the HDR color alone (it has no albedo or
    normal guides, unlike its RT filter). Charts are padded first, from valid
    texels only, so edges and leaks do not darken what the filter sees.

    Raises
    ------
    JobError
        When pyoidn is not installed, or OIDN fails.
    """
    try:
        import pyoidn
    except ImportError:
        raise JobError("denoise: true needs Intel Open Image Denoise: pip install 'texbake[denoise]'") from None
    sources = surface[valid].mask if not valid.all() else surface.mask
    image = dilate(surface.to_image(np.maximum(values, 0.0)), sources, GUARD + surface.width + surface.height)
    try:
        out = pyoidn.denoise(np.ascontiguousarray(image, dtype=np.float32), filter_type="RTLightmap")
    except (RuntimeError, ValueError, TypeError) as exc:
        raise JobError(f"denoise: Open Image Denoise failed: {exc}") from None
    return np.asarray(out, dtype=np.float32).reshape(-1, 3)[surface.linear_index]
