"""Every value domain x container x pixel type x codec: decoded by an independent reader to the map's own
values within the codec's tolerance, or refused by `validate` naming the map and the file.

One job per domain bakes its map into every container at once, beside a float EXR reference of the
same values (`float_encoding: raw` for vectors). Each file is then read back by a reader texbake does
not write with: OIIO's PNG/TIFF/EXR readers, OIIO's DDS reader (bcdec's BCn decoders),
texture2ddecoder (Perfare's BCn decoders) for KTX2 blocks, and three.js's Basis transcoder for Basis
KTX2 (where Node.js and tools/ are installed). Values are decoded by what the file itself declares
(`texbake:normal_encoding`, `texbake:scale` / `texbake:offset`, sRGB) and compared on covered texels.
"""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner
from conftest import ktx_validate

from texbake.cli.main import cli
from texbake.domains import CODEC_STORAGE, UNORM, Domain, StorageProblem, default_codec, file_storage, plan

TOOLS = Path(__file__).resolve().parents[1] / "tools"
NODE = shutil.which("node") if (TOOLS / "node_modules" / "three").is_dir() else None

# One map per domain (YAML flow mappings), on a box with an xatlas layout.
MAPS = {
    Domain.TANGENT_VECTOR: "{type: normal, space: tangent, bump: bumps, strength: 0.05}",
    Domain.VECTOR: "{type: normal, space: object, bump: bumps, strength: 0.05}",
    Domain.SIGNED: "{type: position}",
    Domain.UNIT: "{type: wireframe, width: 3}",
    Domain.COLOR: "{type: albedo, texture: marble}",
    Domain.HDR: "{type: lightmap, samples: 16, bounces: 1}",
    Domain.ID: "{type: id, by: chart}",
}

# (file suffix, pixel type or None, codec or None).
CONTAINERS = [
    (".png", "uint8", None),
    (".png", "uint16", None),
    (".tif", "uint16", None),
    (".exr", "half", None),
    (".tx", "uint8", None),
    (".tx", "half", None),
    *[(".dds", None, codec) for codec in ("bc1", "bc3", "bc4", "bc5", "bc6h", "bc7")],
    *[(".ktx2", None, codec) for codec in ("bc5", "bc6h", "bc7", "uastc", "etc1s")],
    (".dds", None, None),
    (".ktx2", None, None),
]

# Mean absolute error allowed per storage, in stored units ([0, 1]; relative for BC6H).
TOLERANCE = {
    "bc1": 0.04,
    "bc3": 0.04,
    "bc4": 0.01,
    "bc5": 0.01,
    "bc6h": 0.03,
    "bc7": 0.015,
    "uastc": 0.02,
    "etc1s": 0.08,
}
LOSSLESS = {"uint8": 0.5 / 255 + 1e-4, "uint16": 0.5 / 65535 + 1e-5, "half": 2e-3}

CHANNELS = {Domain.UNIT: 1}
BASIS = ("uastc", "etc1s")


def _name(ext: str, pixel_type: str | None, codec: str | None) -> str:
    return f"m_{pixel_type or codec or 'default'}{ext}"


def _expected_codec(domain: Domain, ext: str, codec: str | None) -> str | None:
    if ext not in (".dds", ".ktx2"):
        return None
    return codec or default_codec(ext, domain, CHANNELS.get(domain, 3))


def _problem(domain: Domain, ext: str, pixel_type: str | None, codec: str | None) -> str | None:
    """What texbake.domains.plan says of the combination (None: it is written)."""
    codec = _expected_codec(domain, ext, codec)
    storage = file_storage(f"x{ext}", pixel_type or ("half" if ext == ".exr" else "uint8"), codec)
    try:
        plan(domain, storage, CHANNELS.get(domain, 3), self_describing=domain is not Domain.SIGNED)
    except StorageProblem as exc:
        return str(exc)
    return None


def _config(folder: Path, domain: Domain, entries: list[tuple[str, str | None, str | None]]) -> Path:
    reference = MAPS[domain][:-1] + ", output: ref.exr, pixel_type: float"
    lines = [f"    - {reference}{', float_encoding: raw' if domain.is_vector else ''}}}"]
    lines.append("    - {type: uv_mask, output: mask.png}")
    for ext, pixel_type, codec in entries:
        entry = MAPS[domain][:-1] + f", output: {_name(ext, pixel_type, codec)}"
        if pixel_type:
            entry += f", pixel_type: {pixel_type}"
        if codec:
            entry += f", encoding: {{codec: {codec}}}"
        lines.append(f"    - {entry}}}")
    text = "\n".join(
        [
            "version: 1",
            "meshes: [{primitive: box}]",
            "textures:",
            "  bumps: {type: perlin, coords: position, transform: {scale: 2}}",
            "  marble: {type: marble, coords: position, frequency: 3}",
            "lights: [{type: sun, direction: [0.3, -1, 0.2], irradiance: 3.0}]",
            "bake:",
            "  resolution: 64",
            "  margin: 2",
            "  mesh_output: null",
            "  maps:",
            *lines,
        ]
    )
    path = folder / "job.yaml"
    path.write_text(text + "\n")
    return path


def _read(path: Path) -> tuple[np.ndarray, dict[str, str]]:
    """Level 0 through OIIO's readers (bcdec for DDS), and the file's attributes."""
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    assert not buf.has_error, buf.geterror()
    return pixels, {a.name: str(a.value) for a in buf.spec().extra_attribs}


def _ktx2_level0(path: Path) -> tuple[bytes, int, int]:
    """Level 0's bytes of a KTX2 file, read from its level index (KTX 2.0 spec, section 3.9)."""
    data = path.read_bytes()
    width, height = struct.unpack_from("<2I", data, 20)
    offset, length = struct.unpack_from("<2Q", data, 80)
    return data[offset : offset + length], width, height


def _decode_blocks(path: Path, codec: str) -> np.ndarray:
    """A KTX2 file's level 0 decoded by texture2ddecoder (BCn) or three.js's Basis transcoder."""
    if codec in ("uastc", "etc1s"):
        if NODE is None:
            pytest.skip("needs Node.js and `npm ci --prefix tools` (the Basis transcoder)")
        out = path.with_suffix(".rgba")
        subprocess.run([NODE, str(TOOLS / "ktx2.mjs"), str(path), str(out)], check=True, capture_output=True)
        width = height = 64
        return np.frombuffer(out.read_bytes(), np.uint8).reshape(height, width, 4).astype(np.float32) / 255
    import texture2ddecoder

    data, width, height = _ktx2_level0(path)
    if codec == "bc6h":
        raw = texture2ddecoder.decode_bc6(data, width, height)
    else:
        raw = getattr(texture2ddecoder, f"decode_{codec}")(data, width, height)
    bgra = np.frombuffer(raw, np.uint8).reshape(height, width, 4).astype(np.float32) / 255
    return bgra[..., [2, 1, 0, 3]]


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1, written out here (not OCIO's) as the reader's decode."""
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _decoded(
    stored: np.ndarray, attrs: dict[str, str], domain: Domain, storage_codec: str | None, srgb: bool
) -> np.ndarray:
    """The map's values from what a file stores, by what the file declares."""
    n = 3 if domain is not Domain.UNIT else 1
    if domain.is_vector:
        xy = stored[..., :2] * 2 - 1
        if storage_codec == "bc5":
            z = np.sqrt(np.clip(1 - (xy**2).sum(-1, keepdims=True), 0, 1))  # as BC5 readers rebuild it
            return np.concatenate([xy, z], -1)
        if attrs.get("texbake:normal_encoding", UNORM) == UNORM:
            return stored[..., :3] * 2 - 1
        return stored[..., :3]
    if domain is Domain.SIGNED and "texbake:scale" in attrs:
        scale = np.array(attrs["texbake:scale"].split(), float)
        offset = np.array(attrs["texbake:offset"].split(), float)
        return stored[..., :n] * scale + offset
    if domain in (Domain.COLOR, Domain.HDR, Domain.ID) and srgb:
        return _srgb_to_linear(stored[..., :n])
    return stored[..., :n]


@pytest.mark.slow
@pytest.mark.parametrize("domain", list(MAPS), ids=lambda d: d.value)
def test_every_container_round_trips_or_is_refused(tmp_path, domain):
    accepted = [c for c in CONTAINERS if _problem(domain, *c) is None]
    refused = [c for c in CONTAINERS if _problem(domain, *c) is not None]
    runner = CliRunner()

    # Every refused combination: validate says so (exit 2), naming the map, its domain and the file.
    for ext, pixel_type, codec in refused:
        folder = tmp_path / f"refused_{_name(ext, pixel_type, codec)}"
        folder.mkdir()
        config = _config(folder, domain, [(ext, pixel_type, codec)])
        result = runner.invoke(cli, ["validate", str(config)])
        assert result.exit_code == 2, (ext, pixel_type, codec, result.output)
        assert _name(ext, pixel_type, codec) in result.output and domain.value in result.output, result.output

    # Every accepted one: bake them all, then read each back.
    config = _config(tmp_path, domain, accepted)
    result = runner.invoke(cli, ["bake", str(config), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    ref, _ = _read(tmp_path / "ref.exr")
    mask = _read(tmp_path / "mask.png")[0][..., 0] > 0.5
    if domain is Domain.HDR:
        assert ref[mask].max() > 1.5  # the sun makes values a clipping storage cannot hold
    n = 3 if domain is not Domain.UNIT else 1
    results: dict[str, tuple[float, float]] = {}
    for ext, pixel_type, codec in accepted:
        path = tmp_path / _name(ext, pixel_type, codec)
        used = _expected_codec(domain, ext, codec)
        stored, attrs = _read(path) if ext != ".ktx2" else (_decode_blocks(path, used), {})  # type: ignore[arg-type]
        # 8-bit color is sRGB in integer files and the LDR codecs; BC6H and float files hold it linear.
        ldr_codec = used is not None and used != "bc6h"
        srgb = domain.is_color and (ldr_codec or pixel_type in ("uint8", "uint16"))
        if domain is Domain.HDR and used == "bc6h" and ext == ".ktx2":
            continue  # texture2ddecoder's BC6H gives 8-bit clamped values; the DDS case reads it in full
        got = _decoded(stored, attrs, domain, used, srgb)[mask]
        want = ref[..., :n][mask]
        if domain is Domain.HDR and used != "bc6h" and pixel_type not in ("half", "float"):
            want = np.minimum(want, 1.0)  # clipped: the plan says so
        if domain.is_vector or domain is Domain.SIGNED:
            span = 2.0 if domain.is_vector else np.ptp(ref[..., :n][mask], axis=0).max()
        else:
            span = 1.0
        if used == "bc6h" and domain is Domain.HDR:
            err = float((np.abs(got - want) / np.maximum(np.abs(want), 0.05)).mean())
            limit = TOLERANCE["bc6h"]
        elif used is not None:
            err, limit = float(np.abs(got - want).mean()) / span, TOLERANCE[used] * (1.5 if srgb else 1)
        else:
            err = float(np.abs(got - want).max()) / span
            limit = LOSSLESS[pixel_type or "half"] * (2 if domain.is_vector or domain is Domain.SIGNED else 1)
            if srgb:
                limit = 8 * limit  # sRGB steps are up to ~13x wider in linear near white; 8x covers the content
        results[path.name] = (round(err, 5), limit)
    print("\nmatrix", domain.value, {k: v[0] for k, v in results.items()}, "refused:", [_name(*c) for c in refused])
    failing = {k: v for k, v in results.items() if v[0] > v[1]}
    assert not failing, (domain.value, failing)


def test_the_plan_refuses_what_readers_cannot_decode():
    refused = {
        (d.value, c) for d in Domain for c in CODEC_STORAGE if _problem(d, ".ktx2" if c in BASIS else ".dds", None, c)
    }
    # Object/world-space vectors never go to BC5 (readers rebuild z >= 0); IDs never into lossy blocks;
    # signed data never into a container that keeps no scale/offset; 3 channels never into BC4/BC5.
    assert ("vector", "bc5") in refused and ("tangent_vector", "bc5") not in refused
    assert {("id", c) for c in CODEC_STORAGE} <= refused
    assert {("signed", c) for c in CODEC_STORAGE} <= refused
    assert ("color", "bc4") in refused and ("color", "bc7") not in refused and ("hdr", "bc6h") not in refused


def test_validate_names_pixel_type_on_gpu_files(tmp_path):
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{primitive: box}]\nbake:\n  maps:\n"
        "    - {type: normal, space: tangent, pixel_type: half, output: n.dds}\n"
    )
    result = CliRunner().invoke(cli, ["validate", str(tmp_path / "job.yaml")])
    assert result.exit_code == 2 and "pixel_type half does not apply to .dds" in result.output, result.output


@pytest.mark.slow
@pytest.mark.external
@pytest.mark.skipif(NODE is None, reason="needs Node.js and `npm ci --prefix tools`")
def test_ktx2_facts_read_by_ktx_parse(tmp_path):
    config = _config(tmp_path, Domain.TANGENT_VECTOR, [(".ktx2", None, "bc5")])
    assert CliRunner().invoke(cli, ["bake", str(config), "-q", "--no-cache"]).exit_code == 0
    command = [NODE, str(TOOLS / "ktx2.mjs"), str(tmp_path / "m_bc5.ktx2")]
    run = subprocess.run(command, capture_output=True, text=True, check=True)
    facts = json.loads(run.stdout)
    assert facts["vkFormat"] == 141 and facts["transfer"] == 1  # BC5_UNORM, linear


@pytest.mark.slow
@pytest.mark.parametrize("codec", ["uastc", "etc1s", "bc7"])
def test_ktx2_color_space_matches_its_use(tmp_path, codec):
    """KHR_texture_basisu: color data BT.709 + sRGB, non-color data unspecified primaries + linear."""
    maps = [
        f"    - {{type: normal, space: tangent, output: n.ktx2, encoding: {{codec: {codec}}}}}",
        f"    - {{type: albedo, texture: marble, output: c.ktx2, encoding: {{codec: {codec}}}}}",
    ]
    text = "version: 1\nmeshes: [{primitive: box}]\ntextures:\n  marble: {type: marble}\nbake:\n"
    (tmp_path / "job.yaml").write_text(text + "  resolution: 32\n  mesh_output: null\n  maps:\n" + "\n".join(maps))
    assert CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", "--no-cache"]).exit_code == 0
    facts = {}
    for name in ("n", "c"):
        data = (tmp_path / f"{name}.ktx2").read_bytes()
        dfd = struct.unpack_from("<I", data, 48)[0]  # KTX 2.0 spec 3.1: dfdByteOffset
        primaries, transfer = data[dfd + 13], data[dfd + 14]  # basic block, word 2: model, primaries, transfer
        facts[name] = (primaries, transfer)
    assert facts == {"n": (0, 1), "c": (1, 2)}, facts


@pytest.mark.slow
@pytest.mark.external
def test_every_ktx2_passes_ktx_validate(tmp_path):
    """KTX-Software's validator on every KTX2 codec of a normal map and a color map; Basis files also
    under KHR_texture_basisu's rules (-g: non-color data has unspecified primaries)."""
    maps = [
        f"    - {{type: {kind}, output: {kind}_{codec}.ktx2, encoding: {{codec: {codec}}}}}"
        for kind in ("normal", "albedo")
        for codec in ("uastc", "etc1s", "bc5" if kind == "normal" else "bc7", "bc6h")
    ]
    maps = [m.replace("type: albedo,", "type: albedo, texture: marble,") for m in maps]
    maps = [m.replace("type: normal,", "type: normal, space: tangent,") for m in maps]
    text = "version: 1\nmeshes: [{primitive: box}]\ntextures:\n  marble: {type: marble}\nbake:\n"
    (tmp_path / "job.yaml").write_text(text + "  resolution: 32\n  mesh_output: null\n  maps:\n" + "\n".join(maps))
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    reports = {}
    for path in sorted(tmp_path.glob("*.ktx2")):
        basis = path.stem.endswith(("uastc", "etc1s"))
        reports[path.name] = ktx_validate(path, gltf_basisu=basis)
    assert len(reports) == 8 and reports == dict.fromkeys(reports), reports


@pytest.mark.slow
def test_basis_universal_is_an_extra_and_its_absence_is_said_before_work(tmp_path, monkeypatch):
    """Without the `basisu` extra (alktx2: wheels for Linux x86_64 and Windows only) a Basis KTX2 output
    is refused by validate naming the extra and the BCn alternative; BCn KTX2 still works."""
    import texbake.io.ktx2

    monkeypatch.setattr(texbake.io.ktx2, "basis_available", lambda: False)
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{primitive: box}]\nbake:\n  resolution: 16\n  mesh_output: null\n  maps:\n"
        "    - {type: ao, samples: 2, output: a.ktx2}\n"
    )
    result = CliRunner().invoke(cli, ["validate", str(tmp_path / "job.yaml")])
    assert result.exit_code == 2 and 'pip install "texbake[basisu]"' in result.output and "bc7" in result.output
    (tmp_path / "job.yaml").write_text(
        (tmp_path / "job.yaml").read_text().replace("a.ktx2}", "a.ktx2, encoding: {codec: bc4}}")
    )
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
