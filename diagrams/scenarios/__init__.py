"""Scenarios as data: every CLI scenario is a dataclass of the papers' defaults, read from and
written to YAML with Drake's ``yaml_load_typed`` / ``yaml_dump_typed``.

The project's parameter classes are frozen dataclasses that validate in their constructors;
Drake's YAML reader assigns fields one by one, which a frozen dataclass refuses. The loader
therefore reads into a *mutable twin* of the scenario type, made automatically from its fields
(same names, types and defaults; tuples read as lists), and then builds the real, frozen
objects through their constructors, so every value passes the same validation as in Python.
``--set path=value`` overrides go through the same reader (one YAML mapping per override), so an
unknown path or a value of the wrong type fails the same way as in a file.

The shipped scenarios are the ``*.yaml`` files of this folder (``scenario_files()``); each is the
``yaml_dump_typed`` text of a scenario class's defaults.
"""
from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import types
import typing
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

__all__ = ["ScenarioError", "load_scenario", "dump_scenario", "apply_overrides", "scenario_files"]


class ScenarioError(ValueError):
    """A scenario file or a ``--set`` override that cannot be applied (the message says why)."""


def _is_union(tp) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType)


def _twin_type(tp):
    """The YAML-readable type standing for field type ``tp``."""
    if dataclasses.is_dataclass(tp):
        return twin(tp)
    origin = typing.get_origin(tp)
    if _is_union(tp):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) != 1:
            raise TypeError(f"only Optional[...] unions are supported in scenarios, got {tp!r}")
        return typing.Optional[_twin_type(args[0])]
    if tp is tuple or origin is tuple:
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        elem = args[0] if args and all(a == args[0] for a in args) else float
        return typing.List[_twin_type(elem)]
    if tp is list or origin is list:
        args = typing.get_args(tp)
        return typing.List[_twin_type(args[0]) if args else float]
    return tp


@functools.lru_cache(maxsize=None)
def twin(cls):
    """The mutable dataclass with the fields of dataclass ``cls`` (types resolved, tuples as lists)."""
    hints = typing.get_type_hints(cls)
    default = cls()
    fields = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        value = to_twin(getattr(default, f.name))
        fields.append((f.name, _twin_type(hints[f.name]),
                       dataclasses.field(default_factory=functools.partial(_copy, value))))
    return dataclasses.make_dataclass(f"{cls.__name__}Yaml", fields)


def _copy(value):
    if dataclasses.is_dataclass(value):
        return dataclasses.replace(value)
    if isinstance(value, list):
        return [_copy(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.copy()
    return value


def to_twin(obj):
    """A scenario object as its YAML twin (recursively)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        t = twin(type(obj))
        return t(**{f.name: to_twin(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init})
    if isinstance(obj, tuple):
        return [to_twin(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def from_twin(obj, cls):
    """Build the real (validated) object of type ``cls`` from its twin ``obj``."""
    if obj is None:
        return None
    if _is_union(cls):
        (inner,) = [a for a in typing.get_args(cls) if a is not type(None)]
        return from_twin(obj, inner)
    if dataclasses.is_dataclass(cls):
        hints = typing.get_type_hints(cls)
        kwargs = {f.name: from_twin(getattr(obj, f.name), hints[f.name]) for f in dataclasses.fields(cls) if f.init}
        return cls(**kwargs)
    origin = typing.get_origin(cls)
    if cls is tuple or origin is tuple:
        args = [a for a in typing.get_args(cls) if a is not Ellipsis]
        elem = args[0] if args else None
        return tuple(from_twin(v, elem) if elem is not None else v for v in obj)
    if cls is list or origin is list:
        args = typing.get_args(cls)
        return [from_twin(v, args[0]) if args else v for v in obj]
    return obj


def dump_scenario(scenario) -> str:
    """The YAML text of ``scenario`` (every field, as ``yaml_dump_typed`` writes it)."""
    return yaml_dump_typed(to_twin(scenario))


def _read(schema, text: str, default, what: str):
    try:
        return yaml_load_typed(schema=twin(schema), data=text, defaults=default)
    except (RuntimeError, TypeError, ValueError) as e:
        raise ScenarioError(f"{what}: {e}") from None


def _build(schema, value, what: str):
    try:
        return from_twin(value, schema)
    except (ValueError, TypeError) as e:
        raise ScenarioError(f"{what}: {e}") from None


def _field_paths(cls, prefix: str = "") -> list:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        tp = hints[f.name]
        if _is_union(tp):
            inner = [a for a in typing.get_args(tp) if a is not type(None)]
            tp = inner[0] if len(inner) == 1 else tp
        if dataclasses.is_dataclass(tp):
            out += _field_paths(tp, f"{prefix}{f.name}.")
        else:
            out.append(f"{prefix}{f.name}")
    return out


def apply_overrides(schema, value, overrides) -> object:
    """Apply ``["path=value", ...]`` to the twin ``value`` of ``schema``; returns the new twin,
    checked by building the scenario after each override (an error names that override).

    ``path`` is a dotted field path (``ball.K_H``); ``value`` is YAML (``300``, ``[0.45, 3.5]``,
    ``true``, ``null``). An override may also be a pair ``(label, "path=value")``, ``label``
    naming it in errors (the CLI's shortcut options: ``--duration -1``).
    """
    valid = _field_paths(schema)
    for item in overrides:
        label, item = item if isinstance(item, tuple) else (f"--set {item}", item)
        path, sep, raw = item.partition("=")
        path = path.strip()
        if not sep or not path:
            raise ScenarioError(f"--set {item!r} must be PATH=VALUE (e.g. ball.K_H=300)")
        keys = path.split(".")
        if path not in valid and not any(v.startswith(path + ".") for v in valid):
            raise ScenarioError(f"--set {path}: unknown path; valid paths: {', '.join(valid)}")
        doc = raw.strip() if raw.strip() else "null"
        for k in reversed(keys):
            doc = f"{{{k}: {doc}}}"
        value = _read(schema, doc, value, label)
        _build(schema, value, label)
    return value


def load_scenario(schema, path=None, overrides=()):
    """The scenario of type ``schema``: its defaults, then the YAML file ``path`` (fields it sets
    replace the defaults), then the ``overrides`` (``"path=value"`` strings), validated.

    Raises ``ScenarioError`` (a ValueError) naming the file or override and the problem.
    """
    value = to_twin(schema())
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise ScenarioError(f"--scenario {path}: no such file")
        value = _read(schema, p.read_text(), value, f"--scenario {path}")
        _build(schema, value, f"--scenario {path}")
    value = apply_overrides(schema, value, overrides)
    return _build(schema, value, "scenario")


def scenario_files() -> dict:
    """The shipped scenario files ``{name: path}`` of this package folder."""
    root = Path(str(importlib.resources.files(__name__)))
    return {p.stem: p for p in sorted(root.glob("*.yaml"))}
