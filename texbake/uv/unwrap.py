"""xatlas unwrapping, guarded: it runs in a child process with a timeout.

If xatlas crashes (a signal), fails or times out on the full unwrap, the
fallback segments the mesh into box-projection charts itself and hands them
to xatlas's pack-only path, again in a child. Only if that fails too is the
unwrap an error.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from texbake.errors import UnwrapError
from texbake.io.meshes import Mesh
from texbake.process import run_child
from texbake.uv.box import box_charts
from texbake.uv.layout import UVLayout

_CHILD = Path(__file__).with_name("_xatlas_child.py")
FALLBACK = "fallback: box projection + xatlas pack"
PARALLEL = "xatlas, in parallel pieces, packed once"
# Meshes above this many faces are cut into pieces charted in parallel processes.
PARALLEL_MIN_FACES = 20000
# Faces per piece: xatlas's charting grows faster than linearly with mesh size.
FACES_PER_PIECE = 9000
# Share of the square the denser packing aims its triangles at.
TARGET_FILL = 0.72


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"crashed with {signal.Signals(-code).name}"
        except ValueError:
            return f"died by signal {-code}"
    return f"exited with status {code}"


def _run_child(mode: str, inputs: dict[str, Any], timeout: float) -> dict[str, np.ndarray]:
    """Run xatlas in a child process; raise UnwrapError with the reason on failure."""
    with tempfile.TemporaryDirectory(prefix="texbake-xatlas-") as tmp:
        src, dst = Path(tmp, "in.npz"), Path(tmp, "out.npz")
        np.savez(src, allow_pickle=False, **inputs)
        try:
            proc = run_child([sys.executable, str(_CHILD), mode, str(src), str(dst), str(os.getpid())], timeout)
        except subprocess.TimeoutExpired:
            raise UnwrapError(f"xatlas {mode} timed out after {timeout:g} s") from None
        if proc.returncode != 0 or not dst.exists():
            tail = proc.stderr.decode(errors="replace").strip().splitlines()[-1:] or [""]
            raise UnwrapError(f"xatlas {mode} {_describe_exit(proc.returncode)} {tail[0]}".strip())
        with np.load(dst) as out:
            return {k: out[k] for k in out.files}


def _checked(out: dict[str, np.ndarray], n_faces: int, what: str) -> None:
    if out["indices"].shape != (n_faces, 3):
        raise UnwrapError(f"xatlas {what} returned {out['indices'].shape[0]} faces for {n_faces}")
    if int(out["atlases"]) != 1:
        raise UnwrapError(f"xatlas {what} needed {int(out['atlases'])} atlases; raise the resolution")


def unwrap(
    mesh: Mesh,
    resolution: int,
    padding: int,
    timeout: float = 600.0,
    warn: Callable[[str], None] | None = None,
    options: dict | None = None,
) -> UVLayout:
    """Lay out new UVs for `mesh` with xatlas: chart, then pack all charts once.

    Meshes of PARALLEL_MIN_FACES faces or more are cut into compact pieces
    charted in parallel processes (xatlas's charting grows faster than
    linearly with size). A piece whose charting crashes, hangs or fails gets
    box-projection charts instead. The charts, brought to one texel density,
    are packed by xatlas's pack-only path at a density aimed at
    TARGET_UTILIZATION of the square, lowered until one atlas holds them.

    Parameters
    ----------
    resolution : int
        Texels along the longer side of the target map (xatlas packs for it).
    padding : int
        Texels between charts.
    timeout : float
        Seconds for each xatlas run.
    warn : callable, optional
        Told, in one line, when a fallback is used and why.
    options : dict, optional
        {"charts": {...}, "pack": {...}}: xatlas options by their config names.

    Raises
    ------
    UnwrapError
        When xatlas fails on the packing too.
    """
    from concurrent.futures import ThreadPoolExecutor

    options = options or {}
    where = mesh.source or mesh.name
    workers = os.cpu_count() or 1
    tri = mesh.positions[mesh.faces]
    big = len(mesh.faces) >= PARALLEL_MIN_FACES and workers > 1
    pieces = split_faces(tri.mean(axis=1), FACES_PER_PIECE) if big else [np.arange(len(mesh.faces))]
    # The pieces' own packing is thrown away (everything is packed again below): keep it cheap.
    quick = {"charts": options.get("charts", {}), "pack": {"bilinear": False, "rotate_charts": False}}
    common = {"resolution": np.int64(resolution), "padding": np.int64(0), "options": np.array(json.dumps(quick))}

    def chart(piece: np.ndarray):
        used, local = np.unique(mesh.faces[piece], return_inverse=True)
        sub = Mesh(mesh.name, mesh.positions[used], local.reshape(-1, 3), mesh.normals[used])
        try:
            # Charting reads areas too: tiny triangles are scaled up first (the UVs it returns are in its own units).
            scale = _area_scale(sub.positions, sub.faces, SMALLEST_AREA)
            positions = sub.positions * scale if scale != 1.0 else sub.positions
            out = _run_child("unwrap", {"positions": positions, "faces": sub.faces, **common}, timeout)
            _checked(out, len(piece), "unwrap")
            return used, out["uv"], out["indices"], out["vmapping"], int(out["charts"]), None
        except UnwrapError as exc:
            uv, faces, vmap, n = box_charts(sub)
            return used, uv, faces, vmap, n, str(exc)

    with ThreadPoolExecutor(min(workers, len(pieces))) as pool:
        results = list(pool.map(chart, pieces))

    # Bring the pieces to one texel density (mesh units) and lay them side by side for the packer.
    uv_parts, vmap_parts = [], []
    faces = np.empty_like(mesh.faces)
    start_vertex, x, charts, failures = 0, 0.0, 0, 0
    for piece, (used, uv, pf, vmap, n, failed) in zip(pieces, results):
        if failed:
            failures += 1
            if warn is not None:
                scope = "" if len(pieces) == 1 else f" (a piece of {len(piece)} faces)"
                warn(f"{where}: {failed}{scope}; using {FALLBACK} there")
        q = uv[pf]
        uv_area = (
            0.5
            * np.abs(
                (q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1])
                - (q[:, 1, 1] - q[:, 0, 1]) * (q[:, 2, 0] - q[:, 0, 0])
            ).sum()
        )
        p = tri[piece]
        area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
        scaled = (uv - uv.min(axis=0)) * (np.sqrt(area / uv_area) if uv_area > 0 else 1.0)
        scaled[:, 0] += x
        x = float(scaled[:, 0].max()) * 1.05 + 1e-6
        uv_parts.append(scaled)
        vmap_parts.append(used[vmap])
        faces[piece] = pf + start_vertex
        start_vertex += len(uv)
        charts += n
    method = FALLBACK if failures == len(pieces) else (PARALLEL if len(pieces) > 1 else "xatlas")

    pack = dict(options.get("pack", {}))
    if len(pieces) > 1 and not pack.get("texels_per_unit"):
        # Many charts: xatlas's own density is known to leave most of the square empty; start from
        # the density that fills TARGET_FILL of it (the charts are in mesh units: UV area = surface area).
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
        # (Padding costs fill: start lower the more of it there is, to save failed attempts.)
        fill = max(0.3, TARGET_FILL - 0.05 * padding)
        pack["start_texels_per_unit"] = resolution * np.sqrt(fill / max(area, 1e-300))
    return _pack(
        mesh,
        np.concatenate(uv_parts),
        faces,
        np.concatenate(vmap_parts),
        resolution,
        padding,
        timeout,
        method,
        charts,
        pack,
    )


def _pack(mesh, uv, faces, vertex_map, resolution, padding, timeout, method, charts, pack) -> UVLayout:
    """Pack charts given in mesh units: xatlas's own density first, then raised to fill the square if it can."""
    where = mesh.source or mesh.name
    if pack.get("texels_per_unit"):
        return pack_charts(mesh, uv, faces, vertex_map, resolution, padding, timeout, method, charts, {"pack": pack})
    start = pack.pop("start_texels_per_unit", None)
    if start is not None:
        failed_at = None
        for _ in range(12):
            try:
                denser, _, dsize = _pack_once(
                    mesh, uv, faces, vertex_map, resolution, padding, timeout, method, charts, pack, start
                )
                if max(dsize) <= resolution:
                    if failed_at is None:
                        return denser
                    # One step back up, halfway to the density that overflowed.
                    try:
                        mid, _, msize = _pack_once(
                            mesh,
                            uv,
                            faces,
                            vertex_map,
                            resolution,
                            padding,
                            timeout,
                            method,
                            charts,
                            pack,
                            start * 1.04,
                        )
                        if max(msize) <= resolution:
                            return mid
                    except UnwrapError:
                        pass
                    return denser
            except UnwrapError:
                pass
            failed_at = start
            start *= 0.92
    try:
        layout, tpu, size = _pack_once(
            mesh, uv, faces, vertex_map, resolution, padding, timeout, method, charts, pack, 0.0
        )
    except UnwrapError as exc:
        raise UnwrapError(f"{where}: packing the charts failed: {exc}") from None
    # xatlas's own density often leaves much of the square empty: also try a denser packing aimed at
    # TARGET_FILL of the square (backing off while it overflows), and keep whichever covers more.
    fill = _coverage(layout)
    target = tpu * np.sqrt(TARGET_FILL / max(fill, 1e-6))
    for _ in range(8):
        if target <= tpu * 1.02:
            break
        try:
            denser, _, dsize = _pack_once(
                mesh, uv, faces, vertex_map, resolution, padding, timeout, method, charts, pack, target
            )
        except UnwrapError:
            target *= 0.92
            continue
        if max(dsize) <= resolution:
            return denser if _coverage(denser) > fill else layout
        target *= 0.92
    return layout


def _coverage(layout: UVLayout) -> float:
    """Share of the unit square covered by the layout's triangles (a cheap stand-in for utilization)."""
    t = layout.uv[layout.faces]
    return float(
        0.5
        * np.abs(
            (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
            - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
        ).sum()
    )


SMALLEST_UV_AREA = 1e-4
"""The UV area of the median triangle xatlas's pack is given: smaller ones are scaled up by a power of
two first (xatlas takes a triangle of area below FLT_EPSILON, 1.2e-7, for degenerate and leaves it
out of its chart: its corners stay at (0, 0), and the charts overlap)."""


SMALLEST_AREA = 1e-6
"""The area of the median triangle xatlas's charting is given (in the mesh's units): smaller ones are
scaled up by a power of two first, for the same reason."""


def _area_scale(points: np.ndarray, faces: np.ndarray, smallest: float) -> float:
    """The power of two that brings the median triangle's area (UV or 3D) to `smallest` or above (1: it is)."""
    t = points[faces]
    a, b = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    if points.shape[1] == 2:
        area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    else:
        area = 0.5 * np.linalg.norm(np.cross(a, b), axis=1)
    median = float(np.median(area)) if len(area) else 0.0
    if median <= 0.0 or median >= smallest:
        return 1.0
    return float(2.0 ** np.ceil(0.5 * np.log2(smallest / median)))


def _uv_scale(uv: np.ndarray, faces: np.ndarray) -> float:
    """The power of two that brings the median triangle's UV area to SMALLEST_UV_AREA or above (1: it is)."""
    return _area_scale(uv, faces, SMALLEST_UV_AREA)


def _pack_once(mesh, uv, faces, vertex_map, resolution, padding, timeout, method, charts, pack, tpu):
    # Densities are per UV unit: scaled with the UVs (exactly, by a power of two).
    scale = _uv_scale(uv, faces)
    common = {
        "resolution": np.int64(resolution),
        "padding": np.int64(padding),
        "options": np.array(json.dumps({"pack": {**pack, "texels_per_unit": tpu / scale}})),
    }
    out = _run_child("pack", {"uv": uv * scale if scale != 1.0 else uv, "faces": faces, **common}, timeout)
    _checked(out, len(mesh.faces), "pack")
    layout = UVLayout(
        uv=out["uv"], faces=out["indices"], vertex_map=vertex_map[out["vmapping"]], method=method, charts=charts
    )
    return layout, float(out["texels_per_unit"]) * scale, tuple(int(v) for v in out["size"])


def xatlas_native(mesh: Mesh, resolution: int, padding: int, timeout: float = 600.0) -> UVLayout:
    """xatlas's own chart-and-pack of the whole mesh in one process (the baseline texbake is measured against)."""
    common = {"resolution": np.int64(resolution), "padding": np.int64(padding), "options": np.array("{}")}
    out = _run_child("unwrap", {"positions": mesh.positions, "faces": mesh.faces, **common}, timeout)
    _checked(out, len(mesh.faces), "unwrap")
    return UVLayout(
        uv=out["uv"],
        faces=out["indices"],
        vertex_map=out["vmapping"],
        method="xatlas (native)",
        charts=int(out["charts"]),
    )


def pack_charts(
    mesh: Mesh,
    chart_uv: np.ndarray,
    chart_faces: np.ndarray,
    chart_vertices: np.ndarray,
    resolution: int,
    padding: int,
    timeout: float,
    method: str,
    charts: int | None = None,
    options: dict | None = None,
) -> UVLayout:
    """Pack ready-made charts (laid apart, in any units) into the unit square with xatlas, out of process."""
    common = {
        "resolution": np.int64(resolution),
        "padding": np.int64(padding),
        "options": np.array(json.dumps(options or {})),
    }
    out = _run_child("pack", {"uv": chart_uv, "faces": chart_faces, **common}, timeout)
    _checked(out, len(mesh.faces), "pack")
    return UVLayout(
        uv=out["uv"],
        faces=out["indices"],
        vertex_map=chart_vertices[out["vmapping"]],
        method=method,
        charts=charts,
    )


def split_faces(centers: np.ndarray, max_faces: int) -> list[np.ndarray]:
    """Face indices cut into spatially compact pieces of at most `max_faces`.

    Recursive median bisection of the face centers along the longest axis of
    each piece's bounding box; deterministic.
    """
    pieces, stack = [], [np.arange(len(centers))]
    while stack:
        idx = stack.pop()
        if len(idx) <= max_faces:
            pieces.append(np.sort(idx))
            continue
        c = centers[idx]
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        order = idx[np.argsort(c[:, axis], kind="stable")]
        half = len(order) // 2
        stack += [order[half:], order[:half]]
    return pieces


def over_tiles(mesh: Mesh, layout: UVLayout, tiles: int, resolution: int, padding: int, timeout: float) -> UVLayout:
    """A packed layout's charts spread over UDIM tiles 1001, 1002, ... (rows of ten), at one texel density.

    The charts (connected UV components) go to `tiles` groups of about equal surface area, largest
    first; every group is packed by xatlas into its own tile at the density the fullest group allows
    (lowered until each fits one tile), so a texel covers the same surface in every tile.
    """
    from texbake.udim import tile_offset
    from texbake.uv.metrics import chart_labels

    count, labels = chart_labels(layout)
    if count < tiles:
        raise UnwrapError(f"{mesh.source or mesh.name}: {count} charts cannot fill {tiles} UDIM tiles")
    # Surface area per chart, then the charts to the group with the least area so far, largest first.
    p = mesh.positions[layout.vertex_map[layout.faces]]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    chart_area = np.bincount(labels, weights=area, minlength=count)
    group_of = np.empty(count, dtype=np.int64)
    totals = np.zeros(tiles)
    for chart in np.argsort(-chart_area, kind="stable"):
        group_of[chart] = int(np.argmin(totals))
        totals[group_of[chart]] += chart_area[chart]
    face_group = group_of[labels]
    groups = [np.flatnonzero(face_group == g) for g in range(tiles)]
    # One density for all, in texels per unit of the layout's UVs: the fullest group fills TARGET_FILL
    # of its tile (lowered below while any group overflows).
    share = totals.max() / max(totals.sum(), 1e-300)
    tpu = resolution * np.sqrt(TARGET_FILL / max(_coverage(layout) * share, 1e-12))
    order = np.argsort(-totals, kind="stable")  # the fullest group first: it overflows first

    def pack_all(tpu: float) -> list[UVLayout] | None:
        packed: dict[int, UVLayout] = {}
        for g in order:
            part = _pack_group(mesh, layout, groups[g], resolution, padding, timeout, tpu)
            if part is None:
                return None
            packed[int(g)] = part
        return [packed[g] for g in range(tiles)]

    found, overflowed = None, False
    for _ in range(16):
        found = pack_all(tpu)
        if found is not None:
            break
        overflowed = True
        tpu *= 0.92
    if found is None:
        raise UnwrapError(f"{mesh.source or mesh.name}: the charts do not fit {tiles} UDIM tiles")
    if overflowed:  # one step back up, halfway to the density that overflowed
        found = pack_all(tpu * 1.04) or found
    # Put the tiles together: faces keep the mesh's order; each group's UVs moved to its tile.
    uv_parts, vmap_parts = [], []
    faces = np.empty_like(layout.faces)
    start = 0
    for k, (g, part) in enumerate(zip(groups, found)):
        u, v = tile_offset(1001 + k)
        uv_parts.append(part.uv + [u, v])
        vmap_parts.append(part.vertex_map)
        faces[g] = part.faces + start
        start += len(part.uv)
    return UVLayout(
        uv=np.concatenate(uv_parts),
        faces=faces,
        vertex_map=np.concatenate(vmap_parts),
        method=f"{layout.method} over {tiles} UDIM tiles",
        charts=layout.charts,
    )


def _pack_group(
    mesh: Mesh, layout: UVLayout, faces: np.ndarray, resolution: int, padding: int, timeout: float, tpu: float
) -> UVLayout | None:
    """The charts of `faces` packed by xatlas into one tile at `tpu` texels per layout unit; None when
    they do not fit."""
    used, local = np.unique(layout.faces[faces], return_inverse=True)
    sub = Mesh(
        mesh.name, mesh.positions[layout.vertex_map[used]], local.reshape(-1, 3), mesh.normals[layout.vertex_map[used]]
    )
    try:
        part, _, size = _pack_once(
            sub, layout.uv[used], sub.faces, layout.vertex_map[used], resolution, padding, timeout, "", None, {}, tpu
        )
    except UnwrapError:
        return None
    return part if max(size) <= resolution else None
