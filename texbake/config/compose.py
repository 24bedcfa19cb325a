"""Configs built from several files: `extends:` / `include:`, `vars:` with `${name}`, and `x-` keys.

Everything happens on YAML node trees, before any value is constructed, so that every value keeps the
position (file, line, column) it was written at and errors name the file the value came from.

- `extends: base.yaml` (or a list) bases this config on whole other configs; `include: parts.yaml`
  (or a list) brings in fragments (a file of `textures:`, of `lights:`). Both are read relative to
  the file that names them and merged in order, then this file's own keys on top: mappings merge key
  by key, anything else (a list, a value) is replaced. Bases may extend others (cycles are refused).
  Relative paths *inside* the merged config resolve against the config being baked, wherever the
  key was written.
- `vars: {name: value}` (merged like any key) and `${name}` in a string value: a string that is
  only `${name}` becomes the value itself (a number stays a number, a list a list), otherwise the
  value is written into the string. `$${` is a literal `${`.
- Top-level keys starting with `x-` are ignored: a place for YAML anchors (`x-ao: &ao {...}`) that
  maps then merge with `<<: *ao` (YAML merge keys, overridable key by key).
"""

from __future__ import annotations

import io
import re
from collections.abc import Callable
from pathlib import Path

import yaml

from texbake.errors import ConfigError

MAX_BASES = 32  # files one config may be built from
_VAR = re.compile(r"\$\$\{|\$\{([^}]*)\}")

MAX_EXPANDED = 1 << 20
"""Characters a string may hold after `${name}` expansion (variables that repeat each other grow
exponentially, as YAML aliases do: bounded the same way, at once)."""
_STR = "tag:yaml.org,2002:str"
_MAP = "tag:yaml.org,2002:map"

Compose = Callable[[str, Path], "yaml.Node | None"]
"""compose(text, file) -> the root node of one file's text (positions name `file`)."""


def where(node: yaml.Node, fallback: Path) -> str:
    """`file:line:column` of a node: the file it was written in."""
    mark = node.start_mark
    name = mark.name if mark.name and not mark.name.startswith("<") else str(fallback)
    return f"{name}:{mark.line + 1}:{mark.column + 1}"


def named_stream(text: str, file: Path) -> io.StringIO:
    """`text` as a stream YAML names `file` in its marks."""
    stream = io.StringIO(text)
    stream.name = str(file)  # PyYAML reads a stream's name for its marks
    return stream


def assemble(
    root: yaml.Node | None, file: Path, compose: Compose, read: Callable[[Path], str], chain: tuple[Path, ...] = ()
) -> yaml.Node | None:
    """The config tree of `file`: its bases and fragments merged under it, `vars` substituted, `x-` keys
    dropped.

    Raises
    ------
    ConfigError
        A base that cannot be read or is not a mapping, a cycle, an unknown variable.
    """
    merged = _with_bases(root, file, compose, read, chain)
    if not isinstance(merged, yaml.MappingNode):
        return merged
    variables = _pop(merged, "vars")
    if variables is not None:
        if not isinstance(variables, yaml.MappingNode):
            raise ConfigError(f"{where(variables, file)}: vars: must be a mapping of names to values")
        table = {k.value: v for k, v in variables.value}
        substituted = _substitute(merged, table, file, ())
        assert isinstance(substituted, yaml.MappingNode)
        merged = substituted
    merged.value = [(k, v) for k, v in merged.value if not str(k.value).startswith("x-")]
    return merged


def _with_bases(
    root: yaml.Node | None, file: Path, compose: Compose, read: Callable[[Path], str], chain: tuple[Path, ...]
) -> yaml.Node | None:
    """`root` merged over the files its `extends:` and `include:` name (recursively)."""
    if not isinstance(root, yaml.MappingNode):
        return root
    chain = (*chain, file.resolve())
    bases: list[yaml.Node] = []
    for key in ("extends", "include"):
        named = _pop(root, key)
        if named is None:
            continue
        items = named.value if isinstance(named, yaml.SequenceNode) else [named]
        for item in items:
            if not isinstance(item, yaml.ScalarNode) or not item.value:
                raise ConfigError(f"{where(item, file)}: {key}: name a config file (or a list of them)")
            path = file.parent / item.value  # named as written (relative to the naming file's folder)
            if path.resolve() in chain:
                raise ConfigError(
                    f"{where(item, file)}: {key}: {item.value} is already being read (a cycle:"
                    f" {' -> '.join(p.name for p in (*chain, path.resolve()))})"
                )
            if len(chain) >= MAX_BASES:
                raise ConfigError(f"{where(item, file)}: {key}: more than {MAX_BASES} files deep")
            try:
                text = read(path)
            except ConfigError as exc:
                raise ConfigError(f"{where(item, file)}: {key}: {exc}") from None
            base = _with_bases(compose(text, path), path, compose, read, chain)
            if not isinstance(base, yaml.MappingNode):
                raise ConfigError(f"{where(item, file)}: {key}: {item.value} is not a mapping of config keys")
            bases.append(base)
    merged: yaml.Node = yaml.MappingNode(_MAP, [], start_mark=root.start_mark, end_mark=root.end_mark)
    for base in [*bases, root]:
        merged = merge(merged, base)
    return merged


def merge(base: yaml.Node, over: yaml.Node) -> yaml.Node:
    """`over` merged onto `base`: mappings key by key (recursively), anything else replaced by `over`."""
    if not (isinstance(base, yaml.MappingNode) and isinstance(over, yaml.MappingNode)):
        return over
    if any(k.tag == "tag:yaml.org,2002:merge" for k, _ in over.value):
        return over  # a mapping with `<<:` merge keys is taken whole: YAML merges those itself
    pairs = list(base.value)
    index = {k.value: i for i, (k, _) in enumerate(pairs) if isinstance(k, yaml.ScalarNode)}
    for k, v in over.value:
        i = index.get(k.value) if isinstance(k, yaml.ScalarNode) else None
        if i is None:
            index[k.value] = len(pairs)
            pairs.append((k, v))
        else:
            pairs[i] = (k, merge(pairs[i][1], v))
    return yaml.MappingNode(
        over.tag, pairs, start_mark=over.start_mark, end_mark=over.end_mark, flow_style=over.flow_style
    )


def _pop(mapping: yaml.MappingNode, key: str) -> yaml.Node | None:
    """Remove top-level `key` from a mapping node; its value node, or None."""
    for i, (k, v) in enumerate(mapping.value):
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            del mapping.value[i]
            return v
    return None


def _substitute(
    node: yaml.Node,
    table: dict[str, yaml.Node],
    file: Path,
    using: tuple[str, ...],
    memo: dict[str, yaml.Node] | None = None,
) -> yaml.Node:
    """A copy of `node` with `${name}` in its string values replaced from `table` (`using`: variables being
    expanded; `memo`: variables expanded already, shared as YAML aliases are)."""
    memo = {} if memo is None else memo
    if isinstance(node, yaml.MappingNode):
        pairs = [(k, _substitute(v, table, file, using, memo)) for k, v in node.value]
        return yaml.MappingNode(
            node.tag, pairs, start_mark=node.start_mark, end_mark=node.end_mark, flow_style=node.flow_style
        )
    if isinstance(node, yaml.SequenceNode):
        items = [_substitute(v, table, file, using, memo) for v in node.value]
        return yaml.SequenceNode(
            node.tag, items, start_mark=node.start_mark, end_mark=node.end_mark, flow_style=node.flow_style
        )
    if not (isinstance(node, yaml.ScalarNode) and node.tag == _STR and "$" in node.value):
        return node
    text = node.value
    whole = _VAR.fullmatch(text)
    if whole and whole.group(1) is not None:
        return _value(whole.group(1).strip(), node, table, file, using, memo)
    pieces: list[str] = []
    last = 0
    for m in _VAR.finditer(text):
        pieces.append(text[last : m.start()])
        last = m.end()
        if m.group(1) is None:
            pieces.append("${")  # $${ is a literal ${
            continue
        value = _value(m.group(1).strip(), node, table, file, using, memo)
        if not isinstance(value, yaml.ScalarNode):
            raise ConfigError(
                f"{where(node, file)}: ${{{m.group(1)}}} is a list or mapping: it can only stand"
                " alone in a value, not inside a string"
            )
        pieces.append(value.value)
        if sum(map(len, pieces)) > MAX_EXPANDED:
            name = using[-1] if using else m.group(1).strip()
            raise ConfigError(
                f"{where(node, file)}: ${{{name}}}: expands to more than {MAX_EXPANDED:,} characters"
                " (variables repeating each other)"
            )
    pieces.append(text[last:])
    return yaml.ScalarNode(_STR, "".join(pieces), start_mark=node.start_mark, end_mark=node.end_mark, style=node.style)


def _value(
    name: str,
    used: yaml.Node,
    table: dict[str, yaml.Node],
    file: Path,
    using: tuple[str, ...],
    memo: dict[str, yaml.Node],
) -> yaml.Node:
    """Variable `name` (itself substituted) where `used` names it."""
    if name in memo:
        return memo[name]
    if name not in table:
        known = ", ".join(sorted(table)) or "none defined"
        raise ConfigError(f"{where(used, file)}: ${{{name}}}: no such variable in vars ({known})")
    if name in using:
        raise ConfigError(
            f"{where(used, file)}: ${{{name}}}: the variable refers to itself ({' -> '.join((*using, name))})"
        )
    memo[name] = _substitute(table[name], table, file, (*using, name), memo)
    return memo[name]
