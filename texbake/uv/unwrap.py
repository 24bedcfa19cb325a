"""xatlas unwrapping, guarded: it runs in a child process with a timeout.

If xatlas crashes (a signal), fails or times out on the full unwrap, the
fallback segments the mesh into box-projection charts itself and hands them
to xatlas's pack-only path, again in a child. Only if that fails too is the
unwrap an error.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from texbake.errors import UnwrapError
from texbake.io.meshes import Mesh
from texbake.uv.box import box_charts
from texbake.uv.layout import UVLayout

_CHILD = Path(__file__).with_name("_xatlas_child.py")
FALLBACK = "fallback: box projection + xatlas pack"


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"crashed with {signal.Signals(-code).name}"
        except ValueError:
            return f"died by signal {-code}"
    return f"exited with status {code}"


def _run_child(mode: str, inputs: dict[str, np.ndarray], timeout: float) -> dict[str, np.ndarray]:
    """Run xatlas in a child process; raise UnwrapError with the reason on failure."""
    with tempfile.TemporaryDirectory(prefix="texbake-xatlas-") as tmp:
        src, dst = Path(tmp, "in.npz"), Path(tmp, "out.npz")
        np.savez(src, **inputs)
        try:
            proc = subprocess.run(
                [sys.executable, str(_CHILD), mode, str(src), str(dst)],
                capture_output=True,
                timeout=timeout,
                stdin=subprocess.DEVNULL,
            )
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
    """Lay out new UVs for `mesh` with xatlas.

    Parameters
    ----------
    resolution : int
        Texels along the longer side of the target map (xatlas packs for it).
    padding : int
        Texels between charts.
    timeout : float
        Seconds for each xatlas run.
    warn : callable, optional
        Told, in one line, when the fallback is used and why.
    options : dict, optional
        {"charts": {...}, "pack": {...}}: xatlas options by their config names.

    Raises
    ------
    UnwrapError
        When xatlas fails on both the unwrap and the fallback's packing.
    """
    where = mesh.source or mesh.name
    common = {"resolution": np.int64(resolution), "padding": np.int64(padding), "options": np.array(json.dumps(options or {}))}
    try:
        out = _run_child("unwrap", {"positions": mesh.positions, "faces": mesh.faces, **common}, timeout)
        _checked(out, len(mesh.faces), "unwrap")
        return UVLayout(
            uv=out["uv"],
            faces=out["indices"],
            vertex_map=out["vmapping"],
            method="xatlas",
            charts=int(out["charts"]),
        )
    except UnwrapError as exc:
        reason = str(exc)
    if warn is not None:
        warn(f"{where}: {reason}; using {FALLBACK}")

    chart_uv, chart_faces, chart_vertices, n_charts = box_charts(mesh)
    try:
        return pack_charts(mesh, chart_uv, chart_faces, chart_vertices, resolution, padding, timeout, FALLBACK, n_charts,
                           {"pack": (options or {}).get("pack", {})})  # fmt: skip
    except UnwrapError as exc:
        raise UnwrapError(f"{where}: unwrap failed ({reason}) and so did the fallback ({exc})") from None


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
    common = {"resolution": np.int64(resolution), "padding": np.int64(padding), "options": np.array(json.dumps(options or {}))}
    out = _run_child("pack", {"uv": chart_uv, "faces": chart_faces, **common}, timeout)
    _checked(out, len(mesh.faces), "pack")
    return UVLayout(
        uv=out["uv"],
        faces=out["indices"],
        vertex_map=chart_vertices[out["vmapping"]],
        method=method,
        charts=charts,
    )
