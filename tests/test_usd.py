"""USD output meshes (`mesh_formats: [usd, usdc, usdz]`), read back with Pixar's usd-core: usdchecker's
validators find nothing, every UsdPreviewSurface input reads the map file of its slot with the right
color space, scale and bias, and the mesh, UVs and tangent frames are the ones the maps were baked on."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from conftest import box_job

from texbake.cli.main import cli
from texbake.io.images import read_image

pxr = pytest.importorskip("pxr", reason="the usd extra (usd-core) is not installed")
from pxr import Usd, UsdGeom, UsdShade  # noqa: E402

from texbake.io.usd import checker_report  # noqa: E402

pytestmark = pytest.mark.integration

_MAPS = """\
    - {type: albedo, texture: wood, opacity: holes, alpha_mode: mask, alpha_cutoff: 0.4, output: "{mesh}_albedo.png"}
    - {type: albedo, texture: wood, output: "{mesh}_albedo.dds"}
    - {type: normal, space: tangent, bump: wood, output: "{mesh}_normal.png"}
    - {type: albedo, texture: glow, material: emissive, output: "{mesh}_glow.exr"}
    - {type: ao, samples: 8, output: "maps/{mesh}_ao.png"}"""

_PACK = """\
    - {preset: gltf_orm, roughness: 0.3, metallic: 0.6, output: "{mesh}_orm.png"}"""


def _job(tmp_path: Path, maps: str, pack: str, formats: str) -> Path:
    return box_job(
        tmp_path, f"  resolution: 64\n  maps:\n{maps}\n  pack:\n{pack or '    []'}\n  mesh_formats: {formats}"
    )


def _bake(
    tmp_path: Path, maps: str = _MAPS, pack: str = _PACK, formats: str = "[obj, usd, usdc, usdz]", args: tuple = ()
):
    return CliRunner().invoke(cli, ["bake", str(_job(tmp_path, maps, pack, formats)), "-q", *args])


def _surface(stage: Usd.Stage) -> tuple[UsdGeom.Mesh, UsdShade.Shader]:
    """The stage's mesh and the UsdPreviewSurface its bound material's surface output comes from."""
    mesh = next(UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    material, _ = UsdShade.MaterialBindingAPI(mesh.GetPrim()).ComputeBoundMaterial()
    assert material, "the mesh has no bound material"
    source = material.ComputeSurfaceSource()[0]
    assert source.GetIdAttr().Get() == "UsdPreviewSurface"
    return mesh, source


def _fed_by(surface: UsdShade.Shader, name: str) -> tuple[UsdShade.Shader, str]:
    """The UsdUVTexture feeding `name`, and its output."""
    connected = surface.GetInput(name).GetConnectedSources()[0]
    assert connected, f"{name} is not connected"
    node = UsdShade.Shader(connected[0].source.GetPrim())
    assert node.GetIdAttr().Get() == "UsdUVTexture"
    return node, connected[0].sourceName


def _texels(node: UsdShade.Shader) -> np.ndarray:
    """The texture file a node names, resolved by USD's asset resolver and read with OIIO (as stored:
    UsdUVTexture's channels are the file's, alpha straight)."""
    asset = node.GetInput("file").Get()
    assert asset.resolvedPath, f"{asset.path} does not resolve"
    return read_image(Path(asset.resolvedPath), straight_alpha=True)[0]


@pytest.mark.slow
def test_usd_stages_pass_usdchecker_and_read_every_map_of_their_slots(tmp_path):
    result = _bake(tmp_path)
    assert result.exit_code == 0, result.output
    for name in ("box_baked.usda", "box_baked.usdc", "box_baked.usdz"):
        assert checker_report(tmp_path / name) == [], name  # no error, no warning

    stage = Usd.Stage.Open(str(tmp_path / "box_baked.usda"))
    assert UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetName() == "box"
    mesh, surface = _surface(stage)

    # Base color and its cut-out alpha: the PNG (a DDS is no USD texture), sRGB.
    base, output = _fed_by(surface, "diffuseColor")
    assert output == "rgb" and base.GetInput("sourceColorSpace").Get() == "sRGB"
    assert base.GetInput("file").Get().path == "box_albedo.png"
    np.testing.assert_array_equal(_texels(base), read_image(tmp_path / "box_albedo.png", straight_alpha=True)[0])
    alpha, output = _fed_by(surface, "opacity")
    assert alpha.GetPath() == base.GetPath() and output == "a"
    assert surface.GetInput("opacityThreshold").Get() == pytest.approx(0.4)

    # Tangent-space normals stored n * 0.5 + 0.5: raw, scaled to [-1, 1].
    normal, output = _fed_by(surface, "normal")
    assert output == "rgb" and normal.GetInput("sourceColorSpace").Get() == "raw"
    assert tuple(normal.GetInput("scale").Get()) == (2, 2, 2, 1)
    assert tuple(normal.GetInput("bias").Get()) == (-1, -1, -1, 0)

    # Emission from a linear EXR: raw (scene-linear Rec.709 is what the shader computes in).
    glow, output = _fed_by(surface, "emissiveColor")
    assert glow.GetInput("file").Get().path == "box_glow.exr" and glow.GetInput("sourceColorSpace").Get() == "raw"

    # Occlusion from the AO map (the first of its slot), in a subfolder; roughness and metallic from the ORM.
    ao, output = _fed_by(surface, "occlusion")
    assert ao.GetInput("file").Get().path == "maps/box_ao.png" and output == "r"
    orm, output = _fed_by(surface, "roughness")
    assert output == "g" and orm.GetInput("file").Get().path == "box_orm.png"
    metal, output = _fed_by(surface, "metallic")
    assert metal.GetPath() == orm.GetPath() and output == "b"
    texels = _texels(orm)
    covered = read_image(tmp_path / "maps" / "box_ao.png")[0][..., 0] < 1.0
    np.testing.assert_allclose(texels[covered][:, 1:], [[0.3, 0.6]] * int(covered.sum()), atol=0.5 / 255)

    # Every texture reads the `st` primvar through one reader.
    for node in (base, normal, glow, ao, orm):
        reader = UsdShade.Shader(node.GetInput("st").GetConnectedSources()[0][0].source.GetPrim())
        assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float2" and reader.GetInput("varname").Get() == "st"


@pytest.mark.slow
def test_usd_mesh_is_the_obj_mesh_with_its_uvs_and_mikktspace_frames(tmp_path):
    result = _bake(tmp_path, formats="[obj, usd]")
    assert result.exit_code == 0, result.output
    obj = trimesh.load(tmp_path / "box_baked.obj", process=False)
    stage = Usd.Stage.Open(str(tmp_path / "box_baked.usda"))
    mesh, _ = _surface(stage)
    points = np.asarray(mesh.GetPointsAttr().Get())
    faces = np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    assert set(mesh.GetFaceVertexCountsAttr().Get()) == {3}
    primvars = UsdGeom.PrimvarsAPI(mesh)
    st = primvars.GetPrimvar("st")
    assert st.GetInterpolation() == "vertex" and st.GetTypeName() == "texCoord2f[]"
    uv = np.asarray(st.Get())

    # Corner by corner (position, UV) as the OBJ has them: the same triangles in the same layout.
    def corners(p, f, t):
        return np.sort(np.round(np.concatenate([p[f].reshape(-1, 3), t[f].reshape(-1, 2)], axis=1), 5), axis=0)

    np.testing.assert_allclose(corners(points, faces, uv), corners(obj.vertices, obj.faces, obj.visual.uv), atol=1e-5)

    # Frames per face corner: unit tangents perpendicular to the vertex normal, binormal = sign * N x T.
    normals = np.asarray(mesh.GetNormalsAttr().Get())
    tangents = np.asarray(primvars.GetPrimvar("tangents").Get())
    binormals = np.asarray(primvars.GetPrimvar("binormals").Get())
    assert primvars.GetPrimvar("tangents").GetInterpolation() == "faceVarying"
    assert len(tangents) == len(binormals) == faces.size
    corner_normals = normals[faces.reshape(-1)]
    np.testing.assert_allclose(np.linalg.norm(tangents, axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(np.einsum("ij,ij->i", tangents, corner_normals), 0.0, atol=1e-5)
    np.testing.assert_allclose(
        np.abs(np.einsum("ij,ij->i", np.cross(corner_normals, tangents), binormals)), 1.0, atol=1e-5
    )


@pytest.mark.slow
def test_usdz_holds_the_stage_first_and_its_maps_and_is_byte_identical_run_to_run(tmp_path):
    for run in ("a", "b"):
        folder = tmp_path / run
        folder.mkdir()
        result = _bake(folder, formats="[usdz]", args=("--no-cache",))
        assert result.exit_code == 0, result.output
    package = (tmp_path / "a" / "box_baked.usdz").read_bytes()
    assert package == (tmp_path / "b" / "box_baked.usdz").read_bytes()
    with zipfile.ZipFile(tmp_path / "a" / "box_baked.usdz") as z:
        names = z.namelist()
        assert names[0] == "box_baked.usdc"  # the root layer comes first
        # The PNG and EXR maps it reads (a DDS is no USDZ texture), stored uncompressed.
        assert sorted(names[1:]) == ["box_albedo.png", "box_ao.png", "box_glow.exr", "box_normal.png", "box_orm.png"]
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_STORED}
        assert z.read("box_ao.png") == (tmp_path / "a" / "maps" / "box_ao.png").read_bytes()
    stage = Usd.Stage.Open(str(tmp_path / "a" / "box_baked.usdz"))
    _, surface = _surface(stage)
    assert _fed_by(surface, "occlusion")[0].GetInput("file").Get().path == "box_ao.png"


@pytest.mark.slow
def test_unity_mask_smoothness_is_read_as_roughness_and_directx_normals_flip_green(tmp_path):
    maps = '    - {type: normal, space: tangent, bump: wood, normal_convention: directx, output: "{mesh}_normal.exr"}'
    pack = '    - {preset: unity_mask, roughness: 0.2, metallic: 0.7, output: "{mesh}_mask.png"}'
    result = _bake(tmp_path, maps, pack, "[usd]")
    assert result.exit_code == 0, result.output
    assert checker_report(tmp_path / "box_baked.usda") == []
    stage = Usd.Stage.Open(str(tmp_path / "box_baked.usda"))
    _, surface = _surface(stage)
    mask, output = _fed_by(surface, "roughness")
    metal, metal_output = _fed_by(surface, "metallic")
    assert output == "a" and metal.GetPath() == mask.GetPath() and metal_output == "r"
    assert "occlusion" in [i.GetBaseName() for i in surface.GetInputs() if i.HasConnectedSource()]
    scale, bias = np.asarray(mask.GetInput("scale").Get()), np.asarray(mask.GetInput("bias").Get())
    texels = _texels(mask)
    shader = texels * scale + bias  # what UsdUVTexture hands the surface
    inside = texels[..., 0] > 0.5  # texels of the charts (metallic 0.7; the background is 0)
    np.testing.assert_allclose(shader[inside][:, 3], 0.2, atol=1 / 255)  # roughness = 1 - smoothness
    np.testing.assert_allclose(shader[inside][:, 0], 0.7, atol=0.5 / 255)

    normal, _ = _fed_by(surface, "normal")
    assert tuple(normal.GetInput("scale").Get()) == (2, -2, 2, 1)
    assert tuple(normal.GetInput("bias").Get()) == (-1, 1, -1, 0)


def test_usd_formats_without_usd_core_are_a_config_error_before_any_work(tmp_path, monkeypatch):
    import texbake.io.usd

    monkeypatch.setattr(texbake.io.usd, "usd_available", lambda: False)
    result = CliRunner().invoke(cli, ["validate", str(_job(tmp_path, _MAPS, _PACK, "[glb, usdz]"))])
    assert result.exit_code == 2
    assert "bake.mesh_formats[1]" in result.output and "texbake[usd]" in result.output
    assert not list(tmp_path.glob("*.png"))


@pytest.mark.slow
def test_second_uv_set_keeps_the_mesh_own_uvs_as_st1_and_the_textures_read_st(tmp_path, write_config):
    # A box whose own UVs are a projection (overlapping: a light-map layout must be made anew).
    box = trimesh.creation.box()
    box.visual = trimesh.visual.TextureVisuals(uv=box.vertices[:, :2] * 0.8 + 0.5)
    crate = tmp_path / "crate.obj"
    box.export(crate)
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: {crate}, name: crate}}]
        uv: {{mode: unwrap}}
        textures: {{wood: {{type: wood}}}}
        bake:
          resolution: 32
          maps: [{{type: albedo, texture: wood, output: "{{mesh}}_albedo.png"}}]
          second_uv_set: true
          mesh_formats: [usd]
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    stage = Usd.Stage.Open(str(tmp_path / "crate_baked.usda"))
    mesh, surface = _surface(stage)
    primvars = UsdGeom.PrimvarsAPI(mesh)
    points = np.asarray(mesh.GetPointsAttr().Get())
    faces = np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    source = trimesh.load(crate, process=False, force="mesh")
    # Per corner, (position, UV): the own UVs are the file's; the bake layout is another one.
    own = np.asarray(primvars.GetPrimvar("st1").Get())
    baked = np.asarray(primvars.GetPrimvar("st").Get())

    def corners(p, f, t):
        return np.sort(np.round(np.concatenate([p[f].reshape(-1, 3), t[f].reshape(-1, 2)], axis=1), 5), axis=0)

    np.testing.assert_allclose(
        corners(points, faces, own), corners(source.vertices, source.faces, source.visual.uv), atol=1e-5
    )
    assert not np.allclose(own, baked)
    base, _ = _fed_by(surface, "diffuseColor")
    reader = UsdShade.Shader(base.GetInput("st").GetConnectedSources()[0][0].source.GetPrim())
    assert reader.GetInput("varname").Get() == "st"


@pytest.mark.slow
def test_a_usdz_rebuilt_from_cached_maps_is_the_same_package(tmp_path):
    """The package copies its maps' bytes from wherever they are: the cache's copies when the maps are
    put back rather than baked (here: another mesh format makes the mesh files again, not the maps)."""
    assert _bake(tmp_path, formats="[usdz]").exit_code == 0
    first = (tmp_path / "box_baked.usdz").read_bytes()
    (tmp_path / "box_albedo.png").unlink()
    result = _bake(tmp_path, formats="[usdz, usd]", args=("--json",))
    assert result.exit_code == 0, result.output
    cache = json.loads(result.output)["cache"]
    assert cache["baked"] == 1 and cache["restored"] == 1, cache  # the mesh files; the albedo map
    assert (tmp_path / "box_baked.usdz").read_bytes() == first
