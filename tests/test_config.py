"""Config loading: every class of mistake gives file:line:col, the key path and a hint."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from texbake.config import load_job
from texbake.config.docs import json_schema, markdown
from texbake.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]

VALID = """
version: 1
meshes:
  - name: crate
    path: box.obj
uv:
  mode: unwrap
  padding: 4
textures:
  grid:
    type: checker
    scale: [8, 8]
bake:
  resolution: 64
  margin: 2
  maps:
    - type: albedo
      texture: grid
      output: out/{mesh}_albedo.png
    - type: normal
      space: object
      output: out/{mesh}_normal.exr
"""


def error_of(write_config, text: str) -> str:
    path = write_config(text)
    with pytest.raises(ConfigError) as info:
        load_job(path)
    message = str(info.value)
    assert "\n" not in message
    return message.replace(str(path), "job.yaml")


def test_valid_config_loads(write_config, box_obj):
    job = load_job(write_config(VALID))
    assert job.spec.bake.resolution == (64, 64)
    assert job.spec.meshes[0].label == "crate"
    assert len(job.config_hash) == 64


def test_hash_ignores_comments_and_key_order(write_config, box_obj):
    a = load_job(write_config(VALID, "a.yaml")).config_hash
    reordered = VALID.replace("  mode: unwrap\n  padding: 4\n", "  padding: 4  # texels\n  mode: unwrap\n")
    b = load_job(write_config(reordered, "b.yaml")).config_hash
    c = load_job(write_config(VALID.replace("margin: 2", "margin: 3"), "c.yaml")).config_hash
    assert a == b != c


def test_unknown_key_suggests_closest(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("  margin: 2", "  margn: 2"))
    assert msg == "job.yaml:14:3: bake.margn: unknown key 'margn'; did you mean 'margin'?"


def test_unknown_key_in_map(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("      texture: grid", "      textur: grid"))
    assert msg.startswith("job.yaml:17:7: bake.maps[0].textur: unknown key 'textur'; did you mean 'texture'?")


def test_bad_enum_value_suggests(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("mode: unwrap", "mode: unwarp"))
    assert (
        msg
        == "job.yaml:6:9: uv.mode: invalid value 'unwarp'; did you mean 'unwrap'? (valid: existing, unwrap, planar, cylindrical, spherical, projective, box)"
    )


def test_unknown_map_type(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("type: normal", "type: normals"))
    assert msg.startswith("job.yaml:19:13: bake.maps[1].type: unknown type 'normals'; did you mean 'normal'?")
    from texbake.bake.maps import MAP_KINDS

    listed = msg.split("(valid: ", 1)[1].rstrip(")").split(", ")
    assert sorted(listed) == sorted(MAP_KINDS)  # every registered map type, and nothing else


def test_wrong_type(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("padding: 4", "padding: four"))
    assert msg.startswith("job.yaml:7:12: uv.padding: Input should be a valid integer")


@pytest.mark.parametrize(
    "value, expect", [("0", "greater than or equal to 1"), ("100000", "less than or equal to 16384")]
)
def test_impossible_resolution(write_config, box_obj, value, expect):
    msg = error_of(write_config, VALID.replace("resolution: 64", f"resolution: {value}"))
    assert msg.startswith("job.yaml:13:15: bake.resolution")
    assert expect in msg


def test_missing_required_key(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("      output: out/{mesh}_albedo.png\n", ""))
    assert msg == "job.yaml:16:7: bake.maps[0].output: missing required key 'output'"


def test_short_list(tmp_path, write_config):
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    config = write_config(
        "version: 1\nmeshes: [{path: m.obj, transform: {rotate: [0, 90]}}]\nbake: {maps: [{type: position, output: p.exr}]}\n"
    )
    with pytest.raises(ConfigError) as info:
        load_job(config)
    assert str(info.value) == f"{config}:2:44: meshes[0].transform.rotate: too few values: needs at least 3"


def test_missing_mesh_file(write_config):
    msg = error_of(write_config, VALID)
    assert msg == "job.yaml:4:11: meshes[0].path: file not found: box.obj"


def test_unknown_texture_reference(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("texture: grid", "texture: gird"))
    assert msg == "job.yaml:17:16: bake.maps[0].texture: no texture named 'gird'; did you mean 'grid'? (defined: grid)"


def test_unknown_placeholder(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("{mesh}_albedo", "{mseh}_albedo"))
    assert msg.startswith("job.yaml:18:15: bake.maps[0].output: unknown placeholder '{mseh}'; did you mean 'mesh'?")


def test_duplicate_output(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("{mesh}_normal.exr", "{mesh}_albedo.png"))
    assert msg.endswith("bake.maps[1].output: bake.maps[0] writes the same file")


def test_duplicate_yaml_key(write_config, box_obj):
    msg = error_of(write_config, VALID.replace("  margin: 2", "  margin: 2\n  margin: 3"))
    assert msg == "job.yaml:15:3: duplicate key 'margin'"


def test_yaml_syntax_error(write_config):
    msg = error_of(write_config, "version: 1\nmeshes: [\n")
    assert msg.startswith("job.yaml:3:1: YAML syntax error")


def test_yaml_is_loaded_safely(write_config):
    msg = error_of(write_config, "version: !!python/object/apply:os.system ['true']\n")
    assert "YAML syntax error" in msg and "python/object" in msg


def test_png_cannot_hold_float(write_config, box_obj):
    msg = error_of(
        write_config, VALID.replace("output: out/{mesh}_albedo.png", "output: out/a.png\n      pixel_type: half")
    )
    assert msg.endswith("bake.maps[0].output: PNG cannot store half pixels (use uint8 or uint16 in pixel_type)")


def test_several_meshes_need_mesh_placeholder(write_config, box_obj):
    text = VALID.replace("    path: box.obj\n", "    path: box.obj\n  - primitive: sphere\n").replace(
        "{mesh}_albedo", "albedo"
    )
    msg = error_of(write_config, text)
    assert msg.endswith("bake.maps[0].output: several meshes need '{mesh}' in the output path")


def test_mesh_needs_one_source(write_config):
    msg = error_of(write_config, VALID.replace("    path: box.obj", "    path: box.obj\n    primitive: box"))
    assert msg.startswith("job.yaml:3:5: meshes[0]: give exactly one of 'path' or 'primitive'")


def test_not_a_mapping(write_config):
    assert error_of(write_config, "- 1\n- 2\n").startswith("job.yaml: a config must be a mapping")


def test_every_key_has_a_description():
    schema = json_schema()
    missing = []
    for name, model in [("Job", schema), *schema["$defs"].items()]:
        for key, prop in model.get("properties", {}).items():
            if not prop.get("description"):
                missing.append(f"{name}.{key}")
    assert missing == []


def test_config_reference_is_up_to_date():
    committed = (ROOT / "docs" / "config.md").read_text()
    assert committed == markdown(), "regenerate: python -m texbake.config.docs > docs/config.md"


def test_targets_table_is_up_to_date_and_names_a_source_for_every_value():
    from texbake.targets import CONVENTIONS, TARGETS, table_markdown

    for c in CONVENTIONS.values():
        assert set(c.values) == set(TARGETS) == set(c.sources) and all(c.sources.values()), c.name
    committed = (ROOT / "docs" / "targets.md").read_text()
    assert committed == table_markdown(), "regenerate: python -m texbake.config.docs targets > docs/targets.md"


def test_schema_is_json_and_rejects_unknown_keys():
    schema = json.loads(json.dumps(json_schema()))
    assert schema["additionalProperties"] is False
    assert set(schema["required"]) == {"version", "meshes", "bake"}


def test_committed_json_schema_is_up_to_date():
    committed = json.loads((ROOT / "configs" / "texbake.schema.json").read_text())
    assert committed == json.loads(json.dumps(json_schema())), (
        "regenerate: texbake schema > configs/texbake.schema.json"
    )


@pytest.mark.parametrize("name", ["ao.yaml", "lightmap.yaml"])
def test_preset_configs_validate(tmp_path, name):
    import shutil

    import trimesh

    shutil.copy(ROOT / "configs" / name, tmp_path / name)
    trimesh.creation.box().export(tmp_path / "model.obj")
    assert load_job(tmp_path / name).spec.bake.maps


def test_config_hash_counts_only_the_keys_the_config_sets(write_config, box_obj):
    # A schema that gains keys with defaults keeps the hash (and so the maps' metadata bytes).
    from texbake.config.loader import config_hash

    job = load_job(write_config(VALID, "a.yaml"))
    same = job.spec.model_copy(deep=True)
    assert config_hash(same) == job.config_hash
    explicit = load_job(
        write_config(VALID.replace("version: 1", "version: 1\ncolor: {working_space: lin_rec709}"), "b.yaml")
    )
    assert explicit.config_hash != job.config_hash  # a key the config writes out counts, even at its default
