"""MaterialX documents (`mesh_formats: [mtlx]`), read back with ASWF's MaterialX: the document passes its
own validate() against the standard library, each gltf_pbr input traces to the map file and channel of
its slot, and MaterialX's GLSL generator compiles the material."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import box_job

from texbake.cli.main import cli

mx = pytest.importorskip("MaterialX", reason="the mtlx extra (materialx) is not installed")

pytestmark = pytest.mark.integration


def _job(tmp_path: Path, maps: str, pack: str = "    []") -> Path:
    return box_job(tmp_path, f"  resolution: 32\n  maps:\n{maps}\n  pack:\n{pack}\n  mesh_formats: [mtlx]")


def _bake(tmp_path: Path, maps: str, pack: str = "    []") -> mx.Document:
    result = CliRunner().invoke(cli, ["bake", str(_job(tmp_path, maps, pack)), "-q"])
    assert result.exit_code == 0, result.output
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(tmp_path / "box_baked.mtlx"))
    library = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), library)
    doc.importLibrary(library)
    valid, message = doc.validate()
    assert valid, message
    return doc


def _upstream(doc: mx.Document, name: str) -> list:
    """The nodes an input of the gltf_pbr shader reads from, nearest first."""
    shader = doc.getNodes("gltf_pbr")[0]
    graph = doc.getNodeGraph(shader.getInput(name).getNodeGraphString())
    node = graph.getNode(graph.getOutput(shader.getInput(name).getOutputString()).getNodeName())
    chain = []
    while node is not None:
        chain.append(node)
        upstream = [i.getNodeName() for i in node.getInputs() if i.getNodeName()]
        node = graph.getNode(upstream[0]) if upstream else None
    return chain


def _file(node) -> tuple[str, str]:
    file = node.getInput("file")
    return file.getValueString(), file.getColorSpace()


@pytest.mark.slow
def test_mtlx_reads_each_slot_from_its_map_with_its_color_space_and_compiles_to_glsl(tmp_path):
    maps = (
        '    - {type: albedo, texture: wood, opacity: holes, alpha_mode: mask, alpha_cutoff: 0.4, output: "{mesh}_albedo.png"}\n'
        '    - {type: albedo, texture: wood, output: "{mesh}_albedo.dds"}\n'
        '    - {type: normal, space: tangent, bump: wood, output: "{mesh}_normal.png"}\n'
        '    - {type: ao, samples: 4, output: "maps/{mesh}_ao.png"}'
    )
    pack = '    - {preset: gltf_orm, roughness: 0.3, metallic: 0.6, output: "{mesh}_orm.png"}'
    doc = _bake(tmp_path, maps, pack)
    shader = doc.getNodes("gltf_pbr")[0]
    # Base color: the PNG (a DDS is no MaterialX image), sRGB, its RGB; alpha its A, a MASK at the cutoff.
    base = _upstream(doc, "base_color")
    assert [n.getCategory() for n in base] == ["convert", "image"]
    assert _file(base[-1]) == ("box_albedo.png", "srgb_texture")
    alpha = _upstream(doc, "alpha")
    assert alpha[0].getCategory() == "extract" and alpha[0].getInput("index").getValue() == 3
    assert alpha[-1].getName() == base[-1].getName()
    assert shader.getInput("alpha_mode").getValue() == 1 and shader.getInput(
        "alpha_cutoff"
    ).getValue() == pytest.approx(0.4)
    # Normals: the n * 0.5 + 0.5 PNG straight into normalmap, as data.
    normal = _upstream(doc, "normal")
    assert [n.getCategory() for n in normal] == ["normalmap", "image"]
    assert _file(normal[-1]) == ("box_normal.png", "")
    # Occlusion: the AO map in its subfolder; roughness and metallic: G and B of the ORM.
    assert _file(_upstream(doc, "occlusion")[-1]) == ("maps/box_ao.png", "")
    for name, index in (("roughness", 1), ("metallic", 2)):
        chain = _upstream(doc, name)
        assert chain[0].getInput("index").getValue() == index and _file(chain[-1]) == ("box_orm.png", "")
    # MaterialX's own GLSL generator compiles the material (every node has an implementation).
    import MaterialX.PyMaterialXGenGlsl as glsl
    import MaterialX.PyMaterialXGenShader as gen

    generator = glsl.GlslShaderGenerator.create()
    context = gen.GenContext(generator)
    context.registerSourceCodeSearchPath(mx.getDefaultDataSearchPath())
    material = doc.getNodes("surfacematerial")[0]
    code = generator.generate(material.getName(), material, context).getSourceCode(gen.PIXEL_STAGE)
    assert code.count("texture(") >= 4  # the albedo, normal, AO and ORM images are sampled


@pytest.mark.slow
def test_mtlx_remaps_directx_normals_and_reads_smoothness_as_roughness(tmp_path):
    maps = '    - {type: normal, space: tangent, bump: wood, normal_convention: directx, output: "{mesh}_normal.exr"}'
    pack = '    - {preset: unity_mask, roughness: 0.2, metallic: 0.7, output: "{mesh}_mask.png"}'
    doc = _bake(tmp_path, maps, pack)
    normal = _upstream(doc, "normal")
    assert [n.getCategory() for n in normal] == ["normalmap", "add", "multiply", "add", "multiply", "image"]
    assert normal[4].getInput("in2").getValueString() == "2, -2, 2"  # green flipped into +Y up
    roughness = _upstream(doc, "roughness")
    assert roughness[0].getInput("index").getValue() == 3  # A: smoothness ...
    assert roughness[1].getInput("in2").getValueString() == "0, 0, 0, 1"  # ... as 1 - smoothness
    assert roughness[2].getInput("in2").getValueString() == "1, 1, 1, -1"
    assert _upstream(doc, "metallic")[0].getInput("index").getValue() == 0


def test_mtlx_without_materialx_is_a_config_error(tmp_path, monkeypatch):
    import texbake.io.mtlx

    monkeypatch.setattr(texbake.io.mtlx, "mtlx_available", lambda: False)
    result = CliRunner().invoke(cli, ["validate", str(_job(tmp_path, '    - {type: ao, output: "a.png"}'))])
    assert result.exit_code == 2 and "bake.mesh_formats[0]" in result.output and "texbake[mtlx]" in result.output
