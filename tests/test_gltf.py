"""Every GLB texbake writes passes the Khronos glTF-Validator and reads back with trimesh and pygltflib."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from conftest import ROOT, shared_mesh, validate_gltf

from texbake.cli.main import cli


def _bake(tmp_path: Path, mesh: Path, extra: str = "", res: int = 128, uv: str = "unwrap") -> Path:
    """Bake albedo + tangent normal of `mesh` with a GLB; returns the GLB."""
    config = tmp_path / "job.yaml"
    config.write_text(
        f"""
version: 1
meshes: [{{path: {mesh}, name: m}}]
uv: {{mode: {uv}}}
textures:
  marble: {{type: marble}}
bake:
  resolution: {res}
  maps:
    - {{type: albedo, texture: marble, output: "out/{{mesh}}_albedo.png"}}
    - {{type: normal, space: tangent, output: "out/{{mesh}}_normal.png"}}
  mesh_formats: [glb]
{extra}
"""
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q", "--allow-outside"])
    assert result.exit_code == 0, result.output
    return tmp_path / "out" / "m_baked.glb"


def _check_references(glb: Path) -> None:
    """pygltflib (an independent reader) finds every texture, sampler, texCoord and image the material names."""
    import pygltflib

    doc = pygltflib.GLTF2().load(str(glb))
    attributes = doc.meshes[0].primitives[0].attributes
    for material in doc.materials:
        slots = [material.pbrMetallicRoughness.baseColorTexture, material.normalTexture]
        for slot in filter(None, slots):
            texture = doc.textures[slot.index]
            assert 0 <= texture.source < len(doc.images)
            assert texture.sampler is None or 0 <= texture.sampler < len(doc.samplers)
            assert getattr(attributes, f"TEXCOORD_{slot.texCoord or 0}") is not None
            assert doc.images[texture.source].mimeType == "image/png"
    loaded = trimesh.load(glb, force="mesh")
    assert len(loaded.faces) > 0 and np.isfinite(loaded.vertices).all()


@pytest.mark.slow
@pytest.mark.external
def test_quickstart_and_shared_mesh_glbs_pass_the_validator(tmp_path):
    quick = tmp_path / "quick"
    result = CliRunner().invoke(
        cli, ["bake", str(ROOT / "examples/quickstart/quickstart.yaml"), "--out", str(quick), "-q"]
    )
    assert result.exit_code == 0, result.output
    glbs = sorted(quick.glob("*.glb"))
    # Degenerate faces (suzanne) used to leave zero-length NORMAL/TANGENT vectors.
    for name in ("suzanne.obj", "spot.obj", "cow.obj", "teapot.obj", "stanford-bunny-uv.obj"):
        folder = tmp_path / Path(name).stem
        folder.mkdir()
        glbs.append(_bake(folder, shared_mesh(name), uv="existing" if name == "stanford-bunny-uv.obj" else "unwrap"))
    box_folder = tmp_path / "box"
    box_folder.mkdir()
    trimesh.creation.box().export(box_folder / "box.obj")
    glbs.append(_bake(box_folder, box_folder / "box.obj", "  second_uv_set: false"))
    for glb in glbs:
        _check_references(glb)
    reports = validate_gltf(glbs)
    assert [(Path(r["file"]).name, r["errors"], r["warnings"], r["messages"]) for r in reports] == [
        (g.name, 0, 0, []) for g in glbs
    ]


@pytest.mark.external
def test_impostor_billboard_glb_passes_the_validator(tmp_path):
    config = tmp_path / "job.yaml"
    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "ball.obj")
    config.write_text(
        """
version: 1
meshes: [{path: ball.obj, albedo: {type: marble, coords: position}}]
bake:
  impostors:
    - {layout: billboard, frame_size: 32, maps: [albedo], output: "{mesh}_{map}.png", mesh_output: "{mesh}_cards.glb"}
  mesh_output: null
"""
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    (report,) = validate_gltf([tmp_path / "ball_cards.glb"])
    assert (report["errors"], report["warnings"]) == (0, 0), report["messages"]


def test_planar_checker_on_positions_reads_their_first_two_coordinates(tmp_path):
    # It used to fail with an internal error (a 2-vector scale broadcast against 3D points).
    from texbake.textures.procedural import checker

    points = np.array([[0.1, 0.1, 0.9], [0.6, 0.1, 0.2], [0.6, 0.6, 0.7]])
    np.testing.assert_array_equal(checker(points[:, :2], (2.0, 2.0)), [0, 1, 0])
    trimesh.creation.icosphere(subdivisions=1).export(tmp_path / "ball.obj")
    (tmp_path / "job.yaml").write_text(
        """
version: 1
meshes: [{path: ball.obj, albedo: {type: checker, coords: position}}]
bake:
  impostors: [{layout: billboard, frame_size: 16, maps: [albedo], output: "{mesh}_{map}.png"}]
  mesh_output: null
"""
    )
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q"])
    assert result.exit_code == 0, result.output
