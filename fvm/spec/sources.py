"""Where a config's data comes from: its file, the files it ``extends``, and ``--set`` overrides.

``extends = "column_default_dem.toml"`` (relative to the extending file) takes that file's
tables and replaces what the extending file gives: tables merge key by key, any other value
(numbers, strings, lists, and arrays of tables such as ``[[layer]]``) is replaced whole. Chains
are allowed, loops are errors. Files a config
names with ./ or ../ are relative to the top config's folder. ``--set material.damping=0.2``
sets one key after that (the value is read as TOML, else taken as a string). A config built
this way is run as one TOML text (:func:`dumps`, kept in results.h5 and the run's config.toml).
"""
from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

from ..material.schema import ConfigError

EXTENDS = "extends"


def read(path: Path, overrides=()) -> tuple[dict, str]:
    """The config's data with its bases and overrides applied, and the text it runs as (the
    file's own text when it neither extends nor is overridden)."""
    data, text = _read_chain(Path(path), ())
    for item in overrides:
        key, value = parse_override(item)
        set_key(data, key, value)
    if text is None or overrides:
        header = f"# {Path(path).name}" + (f" with --set {' '.join(overrides)}" if overrides else "")
        text = f"{header}, resolved (extends and overrides applied)\n" + dumps(data)
    return data, text


def _read_chain(path: Path, seen: tuple) -> tuple[dict, str | None]:
    if not path.is_file():
        raise ConfigError(f"config: file not found: {path}")
    if path.resolve() in seen:
        raise ConfigError(f"config: {path} extends itself (through {' -> '.join(p.name for p in seen)})")
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config: {path} is not valid TOML: {exc}") from None
    base = data.pop(EXTENDS, None)
    if base is None:
        return data, text
    if not isinstance(base, str):
        raise ConfigError(f"[config] {EXTENDS} = {base!r}: must be a file name (a string)")
    base_data, _ = _read_chain(path.parent / base, seen + (path.resolve(),))
    return merge(base_data, data), None


def merge(base: dict, top: dict) -> dict:
    """``top`` over ``base``: tables merged key by key, other values replaced."""
    out = dict(base)
    for key, value in top.items():
        out[key] = merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def parse_override(item: str) -> tuple[str, object]:
    """``"table.key=value"`` -> ("table.key", value): value as TOML (``0.2``, ``true``,
    ``[1, 2]``, ``"x"``), else the bare text as a string."""
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {item!r}: expected table.key=value")
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return key, value


def set_key(data: dict, key: str, value) -> None:
    *tables, name = key.split(".")
    node = data
    for i, t in enumerate(tables):
        node = node.setdefault(t, {})
        if not isinstance(node, dict):
            raise ConfigError(f"--set {key}: {'.'.join(tables[:i + 1])} is not a table")
    node[name] = value


def dumps(data: dict) -> str:
    """TOML text of ``data`` (strings, numbers, booleans, lists and tables), read back exactly."""
    return "\n".join(_table(None, data)).lstrip("\n") + "\n"


def _tables(v) -> bool:
    """An array of tables (``[[layer]]``)."""
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _table(name: str | None, table: dict) -> list[str]:
    lines = ([] if name is None else ["", f"[{name}]"])
    lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items() if not isinstance(v, dict) and not _tables(v)]
    for k, v in table.items():
        full = _key(k) if name is None else f"{name}.{_key(k)}"
        if isinstance(v, dict):
            lines += _table(full, v)
        elif _tables(v):   # [[full]] per item; its sub-tables [full.sub] follow it (TOML: the last item's)
            for item in v:
                block = _table(full, item)
                block[1] = f"[[{full}]]"
                lines += block
    return lines


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise ConfigError(f"config: cannot write {v!r} as TOML")
