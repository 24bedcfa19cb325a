"""The package's layering (DESIGN.md): lower layers never import higher ones; only the CLI imports click."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "texbake"
CLI = ROOT / "cli"  # installed as texbake.cli

# Lower numbers sit lower: a module may import its own layer and those below it.
RANK = {
    "errors": 0,
    "_version": 0,
    "rotation": 0,
    "process": 0,
    "summary": 0,
    "registry": 0,
    "threads": 0,
    "progress": 0,
    "domains": 0,
    "targets": 0,
    "udim": 0,
    "texture_sets": 0,
    "io": 1,
    "config": 2,
    "texel_cover": 2,
    "uv": 3,
    "textures": 3,
    "envmap": 3,
    "raytrace": 4,
    "bake": 5,
    "outputs": 6,
    "pipeline": 7,
    "cli": 8,
    "__main__": 8,
    "__init__": 8,
}

# Imports that break the order today, each to be removed (the test fails once one is gone, so the list
# only shrinks).
KNOWN: set[tuple[str, str]] = set()


def _sources() -> list[tuple[str, Path]]:
    """(layer, file) of every module of the library and of the CLI."""
    library = [(p.relative_to(PACKAGE).with_suffix("").parts[0], p) for p in PACKAGE.rglob("*.py")]
    return library + [("cli", p) for p in CLI.rglob("*.py")]


def _imports() -> dict[tuple[str, str], set[str]]:
    """(layer, file) -> the texbake layers it imports, at module level or inside functions."""
    found: dict[tuple[str, str], set[str]] = {}
    for layer, path in _sources():
        rel = path.relative_to(ROOT).with_suffix("")
        names = found.setdefault((layer, str(rel)), set())
        for node in ast.walk(ast.parse(path.read_text())):
            modules = [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            modules += [a.name for a in node.names] if isinstance(node, ast.Import) else []
            names.update(m.split(".")[1] for m in modules if m.startswith("texbake."))
    return found


def test_no_layer_imports_a_higher_one():
    seen = set()
    for (layer, file), targets in _imports().items():
        for target in targets - {layer}:
            if RANK[target] > RANK[layer]:
                seen.add((layer, target))
                assert (layer, target) in KNOWN, f"{file}.py imports texbake.{target}, a higher layer"
    assert seen == KNOWN, f"no longer imported, remove from KNOWN: {KNOWN - seen}"


@pytest.mark.slow
def test_only_the_cli_imports_click():
    for layer, path in _sources():
        rel = path.relative_to(ROOT)
        if layer == "cli":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            names += [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            assert not any(n == "click" or n.startswith("click.") for n in names), f"{rel} imports click"


@pytest.mark.slow
def test_the_library_works_without_click():
    """Load a job and evaluate a texture with click made unimportable."""
    code = (
        "import sys; sys.modules['click'] = None\n"
        "import texbake, numpy as np\n"
        "from texbake.config import load_job\n"
        "print(texbake.evaluate_texture({'type': 'checker'}, uv=np.array([[0.01, 0.01]]))[0, 0])\n"
    )
    proc = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout) == 0.1


def test_every_package_is_installed():
    """pyproject.toml lists the packages (cli/ is mapped in as texbake.cli): none may be forgotten."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(("texbake", *p.parent.relative_to(PACKAGE).parts)) for p in PACKAGE.rglob("__init__.py")}
    found |= {".".join(("texbake.cli", *p.parent.relative_to(CLI).parts)) for p in CLI.rglob("__init__.py")}
    assert set(config["packages"]) == found
    assert config["package-dir"] == {"texbake.cli": "cli"}
    # Every folder of modules is a package (a namespace package would be left out of an install).
    for folder in {p.parent for p in (*PACKAGE.rglob("*.py"), *CLI.rglob("*.py"))}:
        assert (folder / "__init__.py").is_file(), f"{folder} has modules but no __init__.py"
