"""Config keys as dataclass fields: a key's TOML name, kind, unit, check, what it needs and excludes
live in the field's metadata (:func:`key`); the parsers read a table through them (:func:`read_key`)
and ``docs/config.md`` is generated from them (fvm.app.configdoc)."""
from __future__ import annotations

import dataclasses
from dataclasses import field

from ..material.schema import MISSING, Table


def key(kind, default=MISSING, *, doc="", unit="", check=None, choices=None, name=None, needs="", excludes="",
        shown=None):
    """A config key as a dataclass field: TOML ``name`` (default: the field's), ``kind`` (float, int,
    str, bool, list, dict), ``unit``, ``check`` (a (test, why) pair of fvm.material.schema) or
    ``choices``, what it ``needs`` (when it is read or required) and ``excludes``, ``shown``: the
    default as the reference prints it where the field's is not the key's (e.g. computed)."""
    meta = dict(kind=kind, doc=doc, unit=unit, check=check, choices=choices, name=name, needs=needs,
                excludes=excludes, shown=shown)
    if default is MISSING:
        return field(metadata=meta)
    if isinstance(default, (dict, list)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def keys_of(cls) -> list:
    """The config keys of a section dataclass: its fields that carry :func:`key` metadata."""
    return [f for f in dataclasses.fields(cls) if "kind" in f.metadata]


def field_default(f):
    """The default of a section field (``MISSING`` for a required key)."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return MISSING


def read_key(t: Table, cls, attr: str, default=None, required: bool = False):
    """Key ``attr`` of section ``cls`` from table ``t`` through its metadata (check, choices, the
    unit and reason of a required key); ``default`` replaces the field's (``required``: none)."""
    f = next(f for f in dataclasses.fields(cls) if f.name == attr)
    m = f.metadata
    d = MISSING if required else (field_default(f) if default is None else default)
    need = "; ".join(x for x in (m["unit"], f"needed {m['needs']}" if m["needs"] else "") if x)
    if m["choices"]:
        return t.choice(m["name"] or attr, m["choices"], d, need)
    test, why = m["check"] or (None, "")
    return t.get(m["name"] or attr, m["kind"], d, test, why, need)

