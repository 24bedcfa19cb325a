"""The one shape of every extension point: a table by `type` name, filled by a decorator."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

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
