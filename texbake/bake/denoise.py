"""Optional light-map denoising with Intel Open Image Denoise (PyPI `pyoidn`), when installed."""

from __future__ import annotations

import numpy as np

from texbake.bake.surface import Surface
from texbake.errors import JobError


def denoise_lightmap(values: np.ndarray, surface: Surface, valid: np.ndarray) -> np.ndarray:
    """OIDN's RT_LIGHTMAP-style denoise of (N, 3) irradiance laid out in the Surface's image.

    Guides: the normal map (albedo is 1 for irradiance). Raises JobError
    naming the package when pyoidn is not installed.
    """
    try:
        import pyoidn
    except ImportError:
        raise JobError("denoise: true needs Intel Open Image Denoise: pip install pyoidn") from None
    color = surface.to_image(values)
    normal = surface.to_image(surface.normal)
    device = pyoidn.Device()
    device.commit()
    filt = pyoidn.Filter(device, "RTLightmap")
    out = np.zeros_like(color)
    filt.set_image(pyoidn.OIDN_IMAGE_COLOR, color, pyoidn.OIDN_FORMAT_FLOAT3)
    filt.set_image(pyoidn.OIDN_IMAGE_OUTPUT, out, pyoidn.OIDN_FORMAT_FLOAT3)
    filt.commit()
    filt.execute()
    err = device.get_error()
    if err and err[0]:
        raise JobError(f"denoise: Open Image Denoise failed: {err}")
    return out.reshape(-1, 3)[surface.linear_index]
