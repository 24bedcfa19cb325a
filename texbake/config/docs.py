"""The config reference: JSON Schema, and docs/config.md generated from it.

Regenerate the Markdown with `python -m texbake.config.docs > docs/config.md`;
a test fails when the committed file and the schema disagree.
"""

from __future__ import annotations

import json
from typing import Any

from texbake.config.schema import job_model


def json_schema() -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of the config, with every key described."""
    schema = job_model().model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "texbake config, version 1"
    return schema


def _type_of(prop: dict[str, Any], defs: dict[str, Any]) -> str:
    if "$ref" in prop:
        return prop["$ref"].rsplit("/", 1)[-1]
    if "const" in prop:
        return f"`{prop['const']}`"
    if "enum" in prop:
        return " \\| ".join(f"`{v}`" for v in prop["enum"])
    if "anyOf" in prop:
        return " or ".join(_type_of(p, defs) for p in prop["anyOf"])
    if "oneOf" in prop:
        return " \\| ".join(_type_of(p, defs) for p in prop["oneOf"])
    kind = prop.get("type", "any")
    if kind == "array":
        if "prefixItems" in prop:
            return "[" + ", ".join(_type_of(p, defs) for p in prop["prefixItems"]) + "]"
        return f"list of {_type_of(prop.get('items', {}), defs)}"
    if kind == "object" and "additionalProperties" in prop and isinstance(prop["additionalProperties"], dict):
        return f"map of name to {_type_of(prop['additionalProperties'], defs)}"
    return str(kind)


def _section(name: str, model: dict[str, Any], defs: dict[str, Any]) -> list[str]:
    lines = [
        f"## {name}",
        "",
        model.get("description", ""),
        "",
        "| key | type | default | description |",
        "| --- | --- | --- | --- |",
    ]
    required = set(model.get("required", []))
    for key, prop in model.get("properties", {}).items():
        default = "required" if key in required else f"`{json.dumps(prop.get('default'))}`"
        desc = prop.get("description", "").replace("|", "\\|")
        lines.append(f"| `{key}` | {_type_of(prop, defs)} | {default} | {desc} |")
    return lines + [""]


def markdown() -> str:
    """The config reference as Markdown."""
    schema = json_schema()
    defs = schema.get("$defs", {})
    lines = [
        "# texbake config reference (version 1)",
        "",
        "Generated from the schema by `python -m texbake.config.docs`; `texbake schema` prints the",
        "same as JSON Schema. Paths are relative to the config file; colors are scene-linear",
        "Rec.709; UV (0, 0) is the bottom-left of a texture.",
        "",
    ]
    lines += _section("Job (top level)", schema, defs)
    for name in sorted(defs):
        if defs[name].get("type") == "object":
            lines += _section(name, defs[name], defs)
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["targets"]:
        from texbake.targets import table_markdown

        print(table_markdown(), end="")
    else:
        print(markdown(), end="")
