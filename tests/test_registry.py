"""One extension point per concept: each registry and the schema name the same types."""

from __future__ import annotations

import typing

import numpy as np
import pytest

from texbake.bake.maps import MAP_KINDS
from texbake.config import schema
from texbake.config.textures import TextureNode
from texbake.raytrace.lights import LIGHT_SAMPLERS
from texbake.textures.graph import EVALUATORS
from texbake.uv import UV_METHODS


def _union_models(annotated: object) -> list[type]:
    """The models of a discriminated union (Annotated[Union[...], Field(discriminator=...)])."""
    return list(typing.get_args(typing.get_args(annotated)[0]))


def _tag(model: type) -> str:
    return typing.get_args(model.model_fields["type"].annotation)[0]  # type: ignore[attr-defined]  # a config model


def test_every_map_type_has_a_baker_and_its_extra_outputs_agree():
    from texbake.config.maps import MAP_MODELS

    bake_spec = schema.job_model().model_fields["bake"].annotation
    models = {_tag(m): m for m in _union_models(typing.get_args(bake_spec.model_fields["maps"].annotation)[0])}
    assert models == MAP_MODELS and set(models) == set(MAP_KINDS)
    for name, model in models.items():
        assert set(getattr(model, "extra_outputs", ())) == set(MAP_KINDS[name].extras), name


def test_every_uv_mode_has_a_layout_maker():
    assert set(typing.get_args(schema.UVSpec.model_fields["mode"].annotation)) == set(UV_METHODS)


def test_every_texture_node_has_an_evaluator_of_its_record():
    """The texture engine evaluates plain records of the config's nodes, never the pydantic models."""
    import dataclasses

    from pydantic import BaseModel

    from texbake.textures.nodes import record_type

    assert {record_type(m) for m in _union_models(TextureNode)} == set(EVALUATORS)
    assert all(dataclasses.is_dataclass(k) and not issubclass(k, BaseModel) for k in EVALUATORS)


def test_every_light_type_is_sampled_and_its_engine_record_holds_its_keys():
    import dataclasses

    from pydantic import BaseModel

    from texbake.config.lights import LIGHT_MODELS
    from texbake.raytrace.lights import LIGHT_ENVIRONMENTS, light_record, record_type

    models = {
        _tag(m): m for m in _union_models(typing.get_args(schema.job_model().model_fields["lights"].annotation)[0])
    }
    assert models == LIGHT_MODELS and set(models) == set(LIGHT_SAMPLERS) | set(LIGHT_ENVIRONMENTS)
    assert not set(LIGHT_SAMPLERS) & set(LIGHT_ENVIRONMENTS)
    for name, model in models.items():
        # `animate` keys are evaluated when the job is loaded (at bake.frame): the engine never sees them.
        record = record_type(model)
        assert {f.name for f in dataclasses.fields(record)} == set(model.model_fields) - {"animate"}, name
        assert not issubclass(record, BaseModel)
    sun = light_record(models["sun"](type="sun", direction=(0, 0, -1), irradiance=2.0))
    assert (sun.type, sun.direction, sun.irradiance, sun.angle) == ("sun", (0.0, 0.0, -1.0), 2.0, 0.0)


def test_every_mesh_format_has_a_writer():
    from texbake.outputs.meshes import MESH_FORMATS

    formats = typing.get_args(typing.get_args(schema.BakeSpec.model_fields["mesh_formats"].annotation)[0])
    assert set(formats) == set(MESH_FORMATS)


def test_every_environment_name_of_the_schema_is_registered():
    from texbake.config import envmaps as E
    from texbake.envmap.files import LAYOUTS
    from texbake.envmap.projections import CONVENTIONS, PROJECTIONS
    from texbake.envmap.tasks import FILTERS

    assert set(typing.get_args(E.ProjectionName)) == set(PROJECTIONS)
    assert set(typing.get_args(E.LayoutName)) == set(LAYOUTS)
    assert set(typing.get_args(E.ConventionName)) == set(CONVENTIONS)
    assert set(typing.get_args(E.FilterName)) == set(FILTERS)
    from click.testing import CliRunner

    from texbake.cli.main import cli

    # The command line offers the registries' names, read from them (a lazy click.Choice).
    help_text = CliRunner().invoke(cli, ["envmap", "convert", "--help"]).output
    for names in (PROJECTIONS, LAYOUTS, CONVENTIONS):
        assert all(name in help_text for name in names)


TOY_MAP = '''
"""A map type in one module: the texel's u coordinate times a gain."""

from typing import Literal

import numpy as np

from texbake.bake.maps import map_type
from texbake.config.maps import MapOutput


class ToyMap(MapOutput):
    """u times `gain` (a data map)."""

    type: Literal["toy_u"]
    """Map type."""

    gain: float = 1.0
    """Multiplies u."""


@map_type("toy_u", model=ToyMap, is_color=False)
def bake_toy(surface, ctx, spec):
    return {"output": (surface.uv[:, :1] * spec.gain).astype(np.float32)}
'''


@pytest.fixture
def registries():
    """Restores the map and light tables (and the job model) after a test that adds a type."""
    from texbake.config.lights import LIGHT_MODELS
    from texbake.config.maps import MAP_MODELS

    tables = (MAP_MODELS, MAP_KINDS, LIGHT_MODELS, LIGHT_SAMPLERS)
    saved = tuple(dict(t) for t in tables)
    yield
    for table, kept in zip(tables, saved, strict=True):
        table.clear()
        table.update(kept)
    schema.job_model()


def test_a_map_type_is_one_new_module(tmp_path, monkeypatch, registries):
    """A toy map type written as one module and imported: the config accepts it (and its keys), `texbake
    schema` lists it, a bake writes it; nothing else was edited."""
    import importlib

    import texbake
    from texbake.config.docs import json_schema
    from texbake.errors import ConfigError
    from texbake.io.images import read_image

    (tmp_path / "toy_map.py").write_text(TOY_MAP)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("toy_map")
    job = {
        "version": 1,
        "meshes": [{"primitive": "plane"}],
        "uv": {"mode": "planar", "planar": {"offset": [0.5, 0.5]}},
        "bake": {
            "resolution": 8,
            "margin": 0,
            "mesh_output": None,
            "maps": [{"type": "toy_u", "output": "toy.exr", "gain": 2}],
        },
    }
    assert "ToyMap" in json_schema()["$defs"]
    with pytest.raises(ConfigError, match="gian"):
        texbake.load_job({**job, "bake": {**job["bake"], "maps": [{"type": "toy_u", "output": "t.exr", "gian": 2}]}})
    texbake.bake_job(job, base_dir=tmp_path)
    toy, _ = read_image(tmp_path / "toy.exr")
    # Every texel of the plane: 2 u at its center, u = (i + 0.5) / 8 (half floats).
    np.testing.assert_allclose(toy[..., 0], np.tile(2 * (np.arange(8) + 0.5) / 8, (8, 1)), atol=1e-3)


TOY_LIGHT = '''
"""A light type in one module: irradiance E straight along each point's normal (a test light)."""

from typing import Literal

import numpy as np

from texbake.config.lights import Animated
from texbake.raytrace.lights import LightSample, light_type


class OverheadLight(Animated):
    """E along the normal of every point, from infinitely far."""

    type: Literal["toy_overhead"]
    """Light type."""

    irradiance: float = 1.0
    """E, W/m^2."""


@light_type("toy_overhead", OverheadLight)
def _overhead(light, x, n, u):
    return LightSample(n.copy(), np.full(len(x), np.inf), np.full((len(x), 3), light.irradiance))
'''


def test_a_light_type_is_one_new_module(tmp_path, monkeypatch, registries):
    """A toy light written as one module and imported: a light map of a plane under it alone, direct light
    only, holds its E at every texel."""
    import importlib

    import texbake
    from texbake.io.images import read_image

    (tmp_path / "toy_light.py").write_text(TOY_LIGHT)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("toy_light")
    job = {
        "version": 1,
        "meshes": [{"primitive": "plane"}],
        "uv": {"mode": "planar", "planar": {"offset": [0.5, 0.5]}},
        "lights": [{"type": "toy_overhead", "irradiance": 2.5}],
        "bake": {
            "resolution": 8,
            "margin": 0,
            "mesh_output": None,
            "maps": [{"type": "lightmap", "output": "lm.exr", "samples": 4, "bounces": 0}],
        },
    }
    texbake.bake_job(job, base_dir=tmp_path)
    lightmap, _ = read_image(tmp_path / "lm.exr")
    np.testing.assert_allclose(lightmap[..., :3], 2.5, rtol=1e-3)


def test_a_plugin_that_cannot_be_imported_is_named_in_one_line(monkeypatch):
    """A broken plugin (an entry point of group texbake.variants) is a TexbakeError naming it, no traceback."""
    from importlib.metadata import EntryPoint

    from texbake import registry
    from texbake.errors import TexbakeError

    broken = EntryPoint(name="studio_maps", value="no_such_module_xyz", group="texbake.variants")
    monkeypatch.setattr(registry, "entry_points", lambda group: [broken] if group == "texbake.variants" else [])
    monkeypatch.setattr(registry, "_loaded", [False])
    with pytest.raises(
        TexbakeError, match=r"plugin studio_maps \(no_such_module_xyz.*cannot be loaded: No module named"
    ):
        registry.load_variants()
