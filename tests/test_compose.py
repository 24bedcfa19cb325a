"""Configs from several files: extends/include with override by key, vars, x- anchors and merge keys, with
errors at file:line in the file the value came from."""

from __future__ import annotations

import textwrap

import pytest

from texbake.config.loader import load_job
from texbake.errors import ConfigError

BASE = """
version: 1
vars: {res: 64, samples: 16}
uv: {mode: unwrap, padding: 2}
bake:
  resolution: ${res}
  margin: 2
  maps:
    - {type: ao, samples: "${samples}", output: "out/{mesh}_ao.png"}
"""


@pytest.fixture
def files(tmp_path, box_obj):
    """write(name, text) -> path, in a folder with box.obj."""

    def write(name: str, text: str):
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text).lstrip("\n"))
        return path

    return write


def test_extends_merges_mappings_by_key_and_replaces_lists(files):
    files("shared/base.yaml", BASE)
    leaf = files(
        "leaf.yaml",
        """
        extends: shared/base.yaml
        meshes: [{path: box.obj}]
        bake:
          margin: 3
        """,
    )
    job = load_job(leaf)
    assert job.spec.bake.margin == 3  # the leaf's key wins
    assert job.spec.bake.resolution == (64, 64)  # the base's key stays, its ${res} filled
    assert [m.type for m in job.spec.bake.maps] == ["ao"] and job.spec.bake.maps[0].samples == 16
    assert job.spec.uv.padding == 2
    # Outputs resolve against the config being baked.
    assert job.base_dir == leaf.parent


def test_a_leaf_list_replaces_the_base_list_and_its_vars_override(files):
    files("base.yaml", BASE)
    leaf = files(
        "leaf.yaml",
        """
        extends: base.yaml
        vars: {res: 32, name: crate}
        meshes: [{path: box.obj, name: "${name}"}]
        bake:
          maps:
            - {type: normal, space: object, output: "out/${name}_n_${res}.exr"}
        """,
    )
    job = load_job(leaf)
    assert job.spec.bake.resolution == (32, 32)  # a number stays a number
    assert [m.output for m in job.spec.bake.maps] == ["out/crate_n_32.exr"]
    assert job.spec.meshes[0].name == "crate"


def test_include_brings_fragments_and_bases_chain(files):
    files("textures.yaml", "textures:\n  grid: {type: checker, scale: [4, 4]}\n")
    files("mid.yaml", "extends: base.yaml\ninclude: [textures.yaml]\n")
    files("base.yaml", BASE)
    leaf = files(
        "leaf.yaml",
        """
        extends: mid.yaml
        meshes: [{path: box.obj}]
        bake: {maps: [{type: albedo, texture: grid, output: "a.png"}]}
        """,
    )
    job = load_job(leaf)
    assert set(job.spec.textures) == {"grid"} and job.spec.bake.maps[0].texture == "grid"
    assert job.spec.bake.resolution == (64, 64)


def test_merge_keys_with_overrides_and_x_anchors(files):
    leaf = files(
        "leaf.yaml",
        """
        version: 1
        x-ao: &ao {type: ao, samples: 16, output: "ao.png"}
        meshes: [{path: box.obj}]
        bake:
          resolution: 32
          maps:
            - <<: *ao
              samples: 8
        """,
    )
    (m,) = load_job(leaf).spec.bake.maps
    assert (m.type, m.samples, m.output) == ("ao", 8, "ao.png")


def test_literal_dollar_brace(tmp_path):
    from texbake.config.loader import parse_text

    data, _ = parse_text("vars: {b: 1}\nx: 'a$${b} ${b}'\ny: ${b}\n", tmp_path / "c.yaml")
    assert data == {"x": "a${b} 1", "y": 1}


@pytest.mark.parametrize(
    ("leaf", "message"),
    [
        (
            "extends: base.yaml\nmeshes: [{path: box.obj, name: '${nope}'}]\n",
            "leaf.yaml:2:32: ${nope}: no such variable in vars (res, samples)",
        ),
        ("extends: missing.yaml\n", "leaf.yaml:1:10: extends: "),
        ("extends: leaf.yaml\n", "leaf.yaml:1:10: extends: leaf.yaml is already being read (a cycle"),
        ("extends: [base.yaml, list.yaml]\n", "leaf.yaml:1:22: extends: list.yaml is not a mapping of config keys"),
        (
            "extends: base.yaml\nvars: {a: '${b}', b: '${a}'}\nmeshes: [{path: box.obj, name: '${a}'}]\n",
            "${a}: the variable refers to itself (a -> b -> a)",
        ),
        (
            "extends: base.yaml\nvars: {l: [1, 2]}\nmeshes: [{path: box.obj, name: 'x${l}'}]\n",
            "${l} is a list or mapping: it can only stand alone",
        ),
    ],
)
def test_errors_name_the_file_and_line(files, leaf, message):
    files("base.yaml", BASE)
    files("list.yaml", "- 1\n")
    path = files("leaf.yaml", leaf)
    with pytest.raises(ConfigError) as exc:
        load_job(path)
    assert message in str(exc.value)


def test_an_error_in_a_base_names_the_base_file(files):
    base = files("shared/base.yaml", BASE.replace("mode: unwrap", "mode: unwrapp"))
    leaf = files("leaf.yaml", "extends: shared/base.yaml\nmeshes: [{path: box.obj}]\n")
    with pytest.raises(ConfigError) as exc:
        load_job(leaf)
    assert str(exc.value).startswith(f"{base}:3:12: uv.mode: invalid value 'unwrapp'")


def test_a_bad_value_names_where_its_variable_is_defined(files):
    files("base.yaml", BASE)
    leaf = files("leaf.yaml", "extends: base.yaml\nvars: {res: big}\nmeshes: [{path: box.obj}]\n")
    with pytest.raises(ConfigError) as exc:
        load_job(leaf)
    assert str(exc.value).startswith(f"{leaf}:2:13: bake.resolution:")
