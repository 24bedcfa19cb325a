"""xatlas, run in a child process: `python _xatlas_child.py MODE IN.npz OUT.npz`.

xatlas 0.0.11 can crash the process (a segmentation fault on some closed,
regular meshes), so texbake never calls it in its own process. This script
imports only numpy and xatlas, reads its inputs from IN.npz and writes
OUT.npz; a crash shows up in the parent as a signal exit code.

Modes
-----
unwrap : positions (V, 3), faces (F, 3) -> charts computed and packed by xatlas
pack   : uv (V, 2), faces (F, 3) -> the given charts packed by xatlas
"""

import json
import os
import sys
from pathlib import Path

import numpy as np
import xatlas

# Config names -> xatlas attribute names, where they differ.
_PACK_NAMES = {"block_align": "blockAlign", "brute_force": "bruteForce"}


def main(mode: str, src: str, dst: str) -> None:
    data = np.load(src)
    atlas = xatlas.Atlas()
    faces = data["faces"].astype(np.uint32)
    if mode == "unwrap":
        atlas.add_mesh(data["positions"].astype(np.float32), faces)
    else:
        atlas.add_uv_mesh(data["uv"].astype(np.float32), faces)
    options = json.loads(str(data["options"])) if "options" in data.files else {}
    pack = xatlas.PackOptions()
    for key, value in options.get("pack", {}).items():
        setattr(pack, _PACK_NAMES.get(key, key), value)
    pack.resolution = int(data["resolution"])
    pack.padding = int(data["padding"])
    chart = xatlas.ChartOptions()
    for key, value in options.get("charts", {}).items():
        setattr(chart, key, value)
    chart.fix_winding = True  # fewer mirrored charts: UV winding follows the mesh's
    atlas.generate(chart_options=chart, pack_options=pack)
    vmapping, indices, uvs = atlas[0]
    # The binding divides by the atlas's own width and height, which need not be equal: scale back
    # to texels and divide by the requested resolution, so charts keep their aspect and padding is in texels.
    # (xatlas may overshoot the requested resolution a little: then the whole atlas is scaled to fit.)
    side = float(max(pack.resolution, atlas.width, atlas.height))
    uvs = uvs * np.array([atlas.width, atlas.height], dtype=np.float64) / side
    np.savez(
        dst,
        vmapping=vmapping.astype(np.int64),
        indices=indices.astype(np.int64),
        uv=uvs.astype(np.float64),
        charts=np.int64(atlas.chart_count),
        atlases=np.int64(atlas.atlas_count),
        utilization=np.float64(atlas.utilization),
        texels_per_unit=np.float64(atlas.texels_per_unit),
        size=np.array([atlas.width, atlas.height], dtype=np.int64),
    )


if __name__ == "__main__":
    # Die with texbake (argv[4] is its pid): a stopped or killed bake leaves no xatlas running.
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from texbake.process import die_with_parent

    die_with_parent(int(sys.argv[4]))
    main(*sys.argv[1:4])
    # Leave without destructors: xatlas's task scheduler can deadlock joining its worker threads in
    # xatlas::Destroy (seen under load, after OUT.npz was written), which would hang the bake.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
