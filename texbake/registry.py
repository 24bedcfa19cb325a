"""The one shape of every extension point: a table by `type` name, filled by a decorator.

The tables live low (texbake.config.maps, texbake.bake.maps, ...); the modules that fill them are
variants in higher layers, imported by `load_variants`: texbake's own packages, then any installed
plugin's (the entry-point group `texbake.variants`, each entry a module whose import registers its
variants).
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from importlib.metadata import entry_points
from typing import Any, TypeVar

from texbake.errors import TexbakeError

F = TypeVar("F", bound=Callable[..., Any])


def registrar(table: dict[str, Any], make: Callable[..., Any] | None = None) -> Callable[..., Callable[[F], F]]:
    """A decorator factory for `table`: `@deco(name, **options)` stores `make(fn, **options)` (or `fn`
    itself) under `name` and returns `fn` unchanged."""

    def decorator(name: str, **options: Any) -> Callable[[F], F]:
        def register(fn: F) -> F:
            table[name] = make(fn, **options) if make is not None else fn
            return fn

        return register

    return decorator


def import_modules(package: str, path: list[str]) -> None:
    """Import every module of a variant package, in name order (each registers its variant as it is)."""
    from pkgutil import iter_modules

    for name in sorted(m.name for m in iter_modules(path)):
        import_module(f"{package}.{name}")


BUILTIN_VARIANTS = ("texbake.bake.kinds", "texbake.raytrace.kinds", "texbake.outputs.formats")
"""texbake's own variant packages: each imports its variant modules, which register themselves."""

_loaded: list[bool] = [False]


def load_variants() -> None:
    """Import every variant package once: texbake's own, then the plugins' entry points."""
    if _loaded[0]:
        return
    _loaded[0] = True
    for name in BUILTIN_VARIANTS:
        import_module(name)
    for entry in entry_points(group="texbake.variants"):
        try:
            entry.load()
        except Exception as exc:  # noqa: BLE001 - a plugin's import may raise anything
            raise TexbakeError(
                f"plugin {entry.name} ({entry.value}, entry point group texbake.variants) cannot be loaded: "
                f"{exc or type(exc).__name__}"
            ) from None
