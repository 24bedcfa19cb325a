"""Light maps: time and noise of the Cornell example's light maps, beside Blender Cycles'.

    python bench/bench_lightmap.py [--reference N (4096)] [--blender-python PATH | --blender PATH] [--keep DIR]

The Cornell example (7 meshes, 128^2 each, 4 bounces) is baked by texbake at several path counts, raw
and denoised, and, when Blender is found, by Cycles (bench/cycles_lightmap.py) into the same UV layouts
with the same light, albedos and bounces. Noise is the relative RMS of the irradiance over every
covered texel against a high-path-count reference of the same renderer (`--reference` paths), averaged
over the meshes; time is the light-map stage (texbake: tracing and denoising; Cycles: the bake
operator), both on this machine's cores. The last column takes out the reference's own noise (see
`without_reference_noise`). The line "equal noise" compares the cheapest texbake setting whose noise
is at most Cycles' at 128 samples with Cycles' time for those 128 samples. `--keep DIR` keeps the
references (4096 paths take about 9 minutes each here) for later runs.

Blender: `--blender-python` names a Python with the `bpy` module (`pip install bpy==4.5.0` into its own
Python 3.11 environment), `--blender` a Blender binary; `TEXBAKE_BLENDER_PYTHON` / `TEXBAKE_BLENDER`
likewise. Without either only texbake is measured.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
# Cycles' area light of power P over area A emits radiance P / (pi A): calibrated against texbake's
# direct light (0 bounces), which agrees to 0.01% on every mesh with this factor.
POWER_PER_RADIANCE = np.pi


def texbake_bake(
    folder: Path, samples: int, *, denoise: bool = False, seed: int = 0, layouts: Path | None = None
) -> tuple[float, dict[str, np.ndarray]]:
    """(seconds of the light-map stage, {mesh: irradiance (H, W, 3)}); with `layouts`, written there
    together with the meshes in their bake UVs."""
    from texbake import bake_job
    from texbake.io.images import read_image

    target = layouts or folder / f"texbake_{samples}{'_dn' if denoise else ''}"
    overrides = {
        "bake.maps[0].samples": samples,
        "bake.maps[0].denoise": denoise,
        "bake.maps[0].seed": seed,
        "bake.maps[0].preview": None,
        "bake.maps[0].output": "{mesh}_irradiance.exr",
    }
    if layouts is None:
        overrides["bake.mesh_output"] = None
    summary = bake_job(folder / "cornell.yaml", out_dir=target, allow_outside=True, overrides=overrides)
    seconds = sum(m.seconds.get("lightmap", 0.0) for m in summary.meshes)
    return seconds, {m.name: read_image(target / f"{m.name}_irradiance.exr")[0] for m in summary.meshes}


def blender_command(args: argparse.Namespace) -> list[str] | None:
    """How to run a bpy script, or None when no Blender is found."""
    python = args.blender_python or os.environ.get("TEXBAKE_BLENDER_PYTHON")
    if python:
        return [python, str(HERE / "cycles_lightmap.py")]
    blender = args.blender or os.environ.get("TEXBAKE_BLENDER") or shutil.which("blender")
    if blender:
        return [
            blender,
            "-b",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "-P",
            str(HERE / "cycles_lightmap.py"),
            "--",
        ]
    return None


def cycles_bake(
    command: list[str], folder: Path, layouts: Path, samples: int, seed: int = 0, margin: int = 0
) -> tuple[float, dict[str, np.ndarray]]:
    """(seconds of Cycles' bake, {mesh: irradiance (H, W, 3)}) of the Cornell scene in texbake's layouts."""
    import yaml

    config = yaml.safe_load((folder / "cornell.yaml").read_text())
    light = dict(config["lights"][0])
    spec = {
        "meshes": [
            {
                "name": Path(m["path"]).stem,
                "obj": str(layouts / f"{Path(m['path']).stem}_baked.obj"),
                "albedo": m["albedo"],
            }
            for m in config["meshes"]
        ],
        "light": {
            "center": light["center"],
            "edge_u": light["edge_u"],
            "edge_v": light["edge_v"],
            "radiance": [light["radiance"] * c for c in light["color"]],
            "power_per_radiance": POWER_PER_RADIANCE,
        },
        "resolution": config["bake"]["resolution"],
        "margin": margin,
        "samples": samples,
        "bounces": config["bake"]["maps"][0]["bounces"],
        "seed": seed,
        "threads": os.cpu_count() or 1,
        "output": str(folder / f"cycles_{samples}_{seed}.npz"),
    }
    spec_file = folder / f"cycles_{samples}_{seed}.json"
    spec_file.write_text(json.dumps(spec))
    run = subprocess.run([*command, str(spec_file)], capture_output=True, text=True)
    found = re.search(r"cycles-bake-seconds ([0-9.]+)", run.stdout)
    if run.returncode != 0 or found is None:
        raise SystemExit(f"Cycles failed:\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}")
    maps = np.load(spec["output"])
    return float(found.group(1)), {k: maps[k] for k in maps.files}


def noise(maps: dict[str, np.ndarray], reference: dict[str, np.ndarray], covered: dict[str, np.ndarray]) -> np.ndarray:
    """Per mesh, the RMS difference from the reference over covered texels, over the reference's mean."""
    errors = []
    for name, ref in reference.items():
        c = covered[name]
        diff = maps[name][c] - ref[c]
        errors.append(np.sqrt((diff**2).mean()) / ref[c].mean())
    return np.array(errors)


def without_reference_noise(rms: np.ndarray, rms_128: np.ndarray, reference: int) -> float:
    """Mean over meshes of the RMS with the reference's own noise taken out: a raw bake of P paths has
    variance s^2 * 128 / P, where s is that of 128 paths, so rms_128^2 = s^2 (1 + 128 / R)."""
    ref_var = rms_128**2 * (128 / reference) / (1 + 128 / reference)
    return float(np.mean(np.sqrt(np.maximum(rms**2 - ref_var, 0.0))))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--reference", type=int, default=4096, help="paths per texel of the references")
    parser.add_argument("--blender-python")
    parser.add_argument("--blender")
    parser.add_argument(
        "--keep",
        type=Path,
        help="keep the references in this folder and reuse them (a change to the tracer needs a new folder)",
    )
    args = parser.parse_args()
    command = blender_command(args)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for f in (ROOT / "examples" / "cornell").iterdir():
            if f.is_file():
                shutil.copy(f, folder / f.name)
        keep = args.keep or folder
        keep.mkdir(parents=True, exist_ok=True)

        # References (their own seeds); the reference bake also writes the meshes with their bake UVs.
        saved, layouts = keep / f"texbake_reference_{args.reference}.npz", keep / "layouts"
        if saved.exists() and layouts.is_dir():
            reference = dict(np.load(saved))
        else:
            _, reference = texbake_bake(folder, args.reference, seed=1000, layouts=layouts)
            np.savez(saved, **reference)
        covered = {k: v.max(axis=2) > 0 for k, v in reference.items()}
        rows: list[tuple[str, float, np.ndarray]] = []
        cycles_rows: dict[int, tuple[str, float, np.ndarray]] = {}
        if command is not None:
            saved = keep / f"cycles_reference_{args.reference}.npz"
            if saved.exists():
                cycles_reference = dict(np.load(saved))
            else:
                _, cycles_reference = cycles_bake(command, folder, layouts, args.reference, seed=1000)
                np.savez(saved, **cycles_reference)
            # Texels both cover: Cycles leaves texels outside the charts black (no margin).
            covered = {k: covered[k] & (cycles_reference[k].max(axis=2) > 0) for k in covered}
            agree = [float(cycles_reference[k][covered[k]].mean() / reference[k][covered[k]].mean()) for k in reference]
            print(
                f"references ({args.reference} paths): Cycles' mean irradiance over texbake's, per mesh:"
                f" {' '.join(f'{a:.4f}' for a in agree)}"
            )
            for samples in (64, 128, 256):
                seconds, maps = cycles_bake(command, folder, layouts, samples)
                cycles_rows[samples] = (f"Cycles {samples} samples", seconds, noise(maps, cycles_reference, covered))
            rows += list(cycles_rows.values())
        else:
            print("Blender not found (--blender-python / --blender): texbake only")
        texbake_rows = {}
        for samples, denoise in ((32, False), (64, False), (128, False), (8, True), (16, True), (32, True), (64, True)):
            seconds, maps = texbake_bake(folder, samples, denoise=denoise)
            label = f"texbake {samples} paths{' + OIDN' if denoise else ''}"
            texbake_rows[(samples, denoise)] = (label, seconds, noise(maps, reference, covered))
        rows += list(texbake_rows.values())

        def corrected(row: tuple[str, float, np.ndarray]) -> float:
            base = cycles_rows[128] if row[0].startswith("Cycles") else texbake_rows[(128, False)]
            return without_reference_noise(row[2], base[2], args.reference)

        print(
            f"{'Cornell light maps, 7 x 128^2, 4 bounces':36s} {'seconds':>8s} {'rel. RMS':>9s} {'less ref. noise':>16s}"
        )
        for row in rows:
            print(f"{row[0]:36s} {row[1]:8.2f} {row[2].mean():9.4f} {corrected(row):16.4f}")
        if 128 in cycles_rows:
            c128 = cycles_rows[128]
            good = [r for r in texbake_rows.values() if corrected(r) <= corrected(c128)]
            if good:
                best = min(good, key=lambda r: r[1])
                print(
                    f"equal noise: {best[0]} ({best[1]:.2f} s, {corrected(best):.4f}) against Cycles 128 samples"
                    f" ({c128[1]:.2f} s, {corrected(c128):.4f}): {c128[1] / best[1]:.2f}x faster"
                )
            raw = texbake_rows[(128, False)]
            # Raw paths: noise falls as 1 / sqrt(paths), so equal noise takes (rms / rms_cycles)^2 the time.
            equal = raw[1] * (corrected(raw) / corrected(c128)) ** 2
            print(
                f"equal noise without denoising: texbake ~{equal:.2f} s against Cycles' {c128[1]:.2f} s"
                f" ({c128[1] / equal:.2f}x)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
