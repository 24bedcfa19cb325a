"""Texture evaluation at 4096^2 (targets on the 2-core machine).

- fBm of Perlin noise, 8 octaves, over a 4096^2 grid: <= 1.5 s (a plain numba
  loop over pixels, parallel over rows, takes about 2.5 s).
- 4096^2 bilinear lookups into a 4096^2 RGBA half texture: <= 0.5 s; OIIO's
  ImageBufAlgo.resample on the same sizes is timed in the same run.
- 4096^2 trilinear lookups with a varying footprint (1 to 64 texels): <= 1 s.

Each figure is the best of 3 runs after a warm-up (compiled kernels cached).
"""

from __future__ import annotations

import sys

import numba
import numpy as np
from _timing import best_of

from texbake.io.images import resample_to
from texbake.textures import parse_node
from texbake.textures.noise import fractal
from texbake.textures.render import render
from texbake.textures.sampling import MipChain, build_mip_chain, sample_image

N = 4096


def main() -> int:
    print(f"threads: {numba.get_num_threads()}")
    u = (np.arange(N) + 0.5) / N
    uv = np.stack(np.meshgrid(u, 1 - u), -1).reshape(-1, 2)

    # fBm kernel alone, and through the whole texture graph (grid, chunks, node) as `texture render` does.
    fp = np.full(len(uv), 8.0 / N)
    t_fbm = best_of(3, lambda: fractal(uv * 8, fp, octaves=8), warmup=True)
    node = parse_node({"type": "fbm", "octaves": 8, "transform": {"scale": 8}})
    t_fbm_graph = best_of(3, lambda: render(node, N, N), warmup=True)

    # Bilinear into RGBA half (stored as float32 after load), against OIIO resample.
    rng = np.random.default_rng(0)
    tex = rng.random((N, N, 4)).astype(np.float16).astype(np.float32)
    chain = MipChain.single(tex)
    t_bilinear = best_of(3, lambda: sample_image(chain, uv, filter="bilinear"), warmup=True)
    t_oiio = best_of(3, lambda: resample_to(tex, N, N), warmup=True)

    # Trilinear with a footprint varying smoothly from 1 to 64 texels across the image.
    mips = build_mip_chain(tex)
    s = np.exp2(uv[:, 1] * 6) / N
    duv = np.column_stack([s, np.zeros_like(s), np.zeros_like(s), s])
    t_tri = best_of(3, lambda: sample_image(mips, uv, filter="bilinear", mipmap="trilinear", duv=duv), warmup=True)

    rows = [
        ("fbm perlin 8 octaves, kernel", t_fbm, 1.5),
        ("fbm perlin 8 octaves, texture graph", t_fbm_graph, 1.5),
        ("bilinear lookups, RGBA", t_bilinear, 0.5),
        ("trilinear lookups, footprint 1-64 texels", t_tri, 1.0),
    ]
    ok = True
    for name, sec, target in rows:
        met = sec <= target
        ok &= met
        print(f"{name:44s} {sec:6.3f} s  (target <= {target} s: {'met' if met else 'MISSED'})")
    print(
        f"{'OIIO ImageBufAlgo.resample, same sizes':44s} {t_oiio:6.3f} s  (texbake bilinear is {t_oiio / t_bilinear:.1f}x faster)"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
