"""The files a config reads are declared on its fields (texbake.config.inputs); validate, the plan and the
cache all ask the one walker."""

from __future__ import annotations

import json
import typing

import numpy as np
import pytest
from click.testing import CliRunner
from pydantic import BaseModel

from texbake.cli.main import cli
from texbake.config.inputs import _marks, inputs, reached
from texbake.config.schema import Job
from texbake.io.images import write_image

# Field names that hold a file the job reads, wherever they appear in the schema.
FILE_FIELDS = {"path", "source", "cage", "image", "source_texture", "config"}


def _models(root: type[BaseModel]) -> set[type[BaseModel]]:
    """Every model reachable from `root`'s field annotations."""
    found: set[type[BaseModel]] = set()
    todo: list[object] = [root]
    while todo:
        tp = todo.pop()
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            if tp in found:
                continue
            found.add(tp)
            todo.extend(f.annotation for f in tp.model_fields.values())
            todo.extend(tp.__subclasses__())
        else:
            todo.extend(typing.get_args(tp))
    return found


def test_every_file_naming_field_of_the_schema_declares_what_it_reads():
    """A new `path`/`source`/`image` field typed as a plain str would be missed by validate and the
    cache: the schema holds none."""
    undeclared = sorted(
        f"{model.__name__}.{name}"
        for model in _models(Job)
        for name in model.model_fields
        if name in FILE_FIELDS and name not in _marks(model) and model.__module__.startswith("texbake.config")
    )
    assert undeclared == []
    assert len([m for m in _models(Job) if _marks(m)]) >= 6  # the walker sees the marks (the test can fail)


def _sky_faces(folder, names=("px", "nx", "py", "ny", "pz", "nz")):
    for i, face in enumerate(names):
        write_image(folder / f"sky_{face}.exr", np.full((8, 8, 3), 0.2 + 0.1 * i, np.float32), pixel_type="half")


CONFIG = """
version: 1
meshes: [{primitive: box, name: box}]
textures: {wood: {type: image, path: wood.png}}
lights: [{type: sky, image: "sky_{face}.exr", projection: cube}]
bake:
  resolution: 16
  maps:
    - {type: albedo, texture: wood, output: "{mesh}_albedo.png"}
    - {type: ao, samples: 4, output: "{mesh}_ao.png"}
    - {type: lightmap, samples: 4, bounces: 0, output: "{mesh}_light.exr"}
"""


@pytest.fixture
def project(tmp_path):
    write_image(tmp_path / "wood.png", np.full((4, 4, 3), 0.5, np.float32), pixel_type="uint8")
    _sky_faces(tmp_path)
    (tmp_path / "job.yaml").write_text(CONFIG)
    return tmp_path


def test_the_walker_finds_each_declared_file_and_follows_texture_names(project):
    from texbake.config.loader import load_job

    job = load_job(project / "job.yaml")
    assert [(i.loc, i.path, i.kind) for i in inputs(job.spec)] == [
        (("textures", "wood", "path"), "wood.png", "image"),
        (("lights", 0, "image"), "sky_{face}.exr", "envmap"),
    ]
    assert [i.path for i in reached(job.spec.bake.maps[0], job.spec.textures)] == ["wood.png"]
    assert reached(job.spec.bake.maps[1], job.spec.textures) == []


def test_validate_reads_a_cube_lights_faces_and_names_a_missing_one(project):
    """A sky light's `{face}` name is six files: present, it validates (it used to be 'file not found');
    one gone, validate names the key and that face."""
    run = CliRunner()
    assert run.invoke(cli, ["validate", str(project / "job.yaml")]).exit_code == 0
    (project / "sky_ny.exr").unlink()
    result = run.invoke(cli, ["validate", str(project / "job.yaml")])
    assert result.exit_code == 2 and "lights[0].image" in result.output and "sky_ny.exr" in result.output


def test_a_changed_cube_face_rebakes_the_ray_traced_maps_only(project):
    """Ray-traced maps read the lights' files, face by face: a stale cache hit before, when the cache
    hashed the `{face}` name (no file) instead of the six faces."""

    def bake() -> dict:
        result = CliRunner().invoke(cli, ["bake", str(project / "job.yaml"), "--json", "--progress", "none"])
        assert result.exit_code == 0, result.output
        return json.loads(result.stdout)["cache"]

    assert bake()["baked"] == 4  # three maps and the mesh output
    write_image(project / "sky_py.exr", np.full((8, 8, 3), 3.0, np.float32), pixel_type="half")
    again = bake()
    # ao and lightmap (every ray-traced map reads the scene's lights), and the mesh output, whose key
    # holds its maps'; the albedo is kept.
    assert again["baked"] == 3 and again["current"] == 1
