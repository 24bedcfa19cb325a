"""Engine-ready textures (targets on the 2-core machine), measured against peers in the same run.

- A 4096^2 8-bit PNG to a tiled, MIP-mapped half EXR: `texbake texture convert` within 1.2x of
  `oiiotool --otex` on the same file with the same filter (lanczos3), both whole processes. texbake's
  EXR holds linear light, so the peer that does the same job linearizes first (`--colorconvert`); plain
  `--otex`, which keeps sRGB codes in the EXR, is printed too.
- KTX2 UASTC (Zstandard 18) and BC7 (DDS) of a 2048^2 map: seconds and PSNR against the source, decoded
  by OIIO's DDS reader (BC7) and by basisu (UASTC).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from texbake.outputs.containers import TextureImage, TextureSettings, write_texture


def _picture(size: int) -> np.ndarray:
    """A photo-like test image: smooth gradients, fine stripes and noise (stored sRGB values)."""
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:size, 0:size] / size
    base = np.stack([x, y, 0.5 + 0.4 * np.sin(60 * x) * np.cos(40 * y)], -1)
    return np.clip(base + rng.normal(0, 0.03, base.shape), 0, 1).astype(np.float32)


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    return float(10 * np.log10(1.0 / max(float(((a - b) ** 2).mean()), 1e-12)))


def _run(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> int:
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        src = folder / "big.png"
        oiio.ImageBuf(_picture(4096)).write(str(src), "uint8")
        texbake = [sys.executable, "-P", "-m", "texbake", "texture", "convert", str(src)]
        oiiotool = shutil.which("oiiotool") or str(Path(sys.executable).parent / "oiiotool")
        _run([*texbake, "-o", str(folder / "warm.exr")])  # first run: imports cached
        ours = min(_run([*texbake, "-o", str(folder / f"t{i}.exr")]) for i in range(3))
        peer = min(_run([oiiotool, str(src), "-otex:filter=lanczos3", str(folder / f"o{i}.exr")]) for i in range(3))
        # The same job: oiiotool's --otex keeps the PNG's sRGB codes; texbake's EXR is linear light.
        same = [oiiotool, str(src), "--colorconvert", "srgb_texture", "lin_rec709", "-otex:filter=lanczos3"]
        linear = min(_run([*same, str(folder / f"l{i}.exr")]) for i in range(3))
        print(
            f"4096^2 PNG -> tiled MIP-mapped EXR (lanczos3): texbake {ours:.2f} s; oiiotool --otex {peer:.2f} s "
            f"({ours / peer:.2f}x); oiiotool --colorconvert srgb_texture lin_rec709 --otex, the same job, "
            f"{linear:.2f} s ({ours / linear:.2f}x; target <= 1.2x)"
        )
        ok &= ours / linear <= 1.2

        picture = _picture(2048)
        image = TextureImage(picture, "Raw", "data")
        for ext, codec in (("ktx2", "uastc"), ("dds", "bc7")):
            path = folder / f"m.{ext}"
            start = time.perf_counter()
            write_texture(path, image, TextureSettings(codec=codec))
            seconds = time.perf_counter() - start
            if ext == "dds":
                decoded = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)[..., :3]
            else:
                import alktx2

                png, _ = alktx2.decode_ktx2_to_bytes(path.read_bytes(), format="png")
                (folder / "d.png").write_bytes(png)
                decoded = oiio.ImageBuf(str(folder / "d.png")).get_pixels(oiio.FLOAT)[..., :3]
            psnr = _psnr(decoded, picture)
            size = path.stat().st_size / 2**20
            print(f"2048^2 {codec} with 12 MIP levels: {seconds:.2f} s, PSNR {psnr:.1f} dB, {size:.2f} MiB")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
