"""Scenarios as data: every CLI scenario is a dataclass of the papers' defaults, read from and
written to YAML with Drake's ``yaml_load_typed`` / ``yaml_dump_typed``.

The project's parameter classes are frozen dataclasses that validate in their constructors;
Drake's YAML reader assigns fields one by one, which a frozen dataclass refuses. The loader
therefore reads into a *mutable twin* of the scenario type, made automatically from its fields
(same names, types and defaults; tuples read as lists), and then builds the real, frozen
objects through their constructors, so every value passes the same validation as in Python.
``--set path=value`` overrides go through the same reader (one YAML mapping per override), so an
unknown path or a value of the wrong type fails the same way as in a file.

Every problem is a ``ScenarioError`` (a ``ValueError``) with a one-line message that names the
file or override and the dotted path of the field (``contact.hand_friction.mu_s``): the text
is first parsed on its own (syntax errors give the line and column; duplicate keys, an empty
file or a root that is not a mapping are refused), then checked against the scenario's field
types (an unknown key names its parent and the closest valid names; a value of the wrong kind
names its path and the expected kind), and only then handed to ``yaml_load_typed``; the
objects are built through their constructors, whose ``ValueError`` is prefixed with the path
of the object that refused its value.

The shipped scenarios are the ``*.yaml`` files of this folder (``scenario_files()``); each is the
``yaml_dump_typed`` text of a scenario class's defaults, every field with a comment above it
that gives its meaning and unit.

Field documentation has one source: the ``Attributes:`` section (Google / napoleon style) of
each scenario and parameter dataclass's docstring, one entry per field, ``name: meaning [unit],
valid range``, continuation lines indented further. ``field_docs`` reads it; the YAML comments
(``dump_scenario``) and the generated scenario reference use it, and a test requires an entry for
every field of every scenario.
"""
from __future__ import annotations

import dataclasses
import difflib
import functools
import importlib.resources
import inspect
import math
import os
import re
import textwrap
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TypeGuard, TypeVar

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

__all__ = ["ScenarioError", "load_scenario", "dump_scenario", "apply_overrides", "scenario_files", "field_docs"]


class ScenarioError(ValueError):
    """A scenario file or a ``--set`` override that cannot be applied (the message says why)."""


#: The scenario class of a ``load_scenario`` call.
_S = TypeVar("_S")
#: An override: ``"path=value"``, or ``(label, "path=value")`` with ``label`` naming it in errors.
Override = str | tuple[str, str]


def _is_union(tp: object) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType)


def _is_dataclass_type(tp: object) -> TypeGuard[type]:
    """``tp`` is a dataclass (the class; field types are classes, never instances)."""
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _twin_type(tp: Any) -> Any:
    """The YAML-readable type standing for field type ``tp``."""
    if _is_dataclass_type(tp):
        return twin(tp)
    origin = typing.get_origin(tp)
    if _is_union(tp):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) != 1:
            raise TypeError(f"only Optional[...] unions are supported in scenarios, got {tp!r}")
        return typing.Optional[_twin_type(args[0])]
    # list[elem] spelt as the GenericAlias it is (the element type is computed); the builtin list:
    # Drake cannot instantiate typing.List in an Optional
    if tp is tuple or origin is tuple:
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        elem = args[0] if args and all(a == args[0] for a in args) else float
        return types.GenericAlias(list, (_twin_type(elem),))
    if tp is list or origin is list:
        list_args = typing.get_args(tp)
        return types.GenericAlias(list, (_twin_type(list_args[0]) if list_args else float,))
    return tp


@functools.lru_cache(maxsize=None)
def twin(cls: type) -> type:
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


def _copy(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.replace(value)
    if isinstance(value, list):
        return [_copy(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.copy()
    return value


def to_twin(obj: Any) -> Any:
    """A scenario object as its YAML twin (recursively)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        t = twin(type(obj))
        return t(**{f.name: to_twin(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init})
    if isinstance(obj, tuple):
        return [to_twin(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _failed_path(path: str, cls: type, message: str) -> str:
    """The dotted path of the field of ``cls`` (at ``path``) that an error message names first
    (``Class.field`` or ``Class.group.field``, the project's convention), else ``path`` itself."""
    for m in re.finditer(rf"\b{re.escape(cls.__name__)}((?:\.\w+)+)", message):
        keys: list[str] = []
        tp: Any = cls
        for key in m.group(1).split(".")[1:]:
            if not (_is_dataclass_type(tp) and key in {f.name for f in dataclasses.fields(tp)}):
                break
            keys.append(key)
            tp = typing.get_type_hints(tp)[key]
            if _is_union(tp):
                inner = [a for a in typing.get_args(tp) if a is not type(None)]
                tp = inner[0] if len(inner) == 1 else tp
        if keys:
            return ".".join([path] + keys if path else keys)
    return path or "(the scenario)"


def from_twin(obj: Any, cls: Any, path: str = "") -> Any:
    """Build the real (validated) object of type ``cls`` from its twin ``obj``; a constructor's
    ``ValueError`` becomes a ``ScenarioError`` that starts with the dotted path of the field."""
    if obj is None:
        return None
    if _is_union(cls):
        (inner,) = [a for a in typing.get_args(cls) if a is not type(None)]
        return from_twin(obj, inner, path)
    if _is_dataclass_type(cls):
        hints = typing.get_type_hints(cls)
        kwargs = {f.name: from_twin(getattr(obj, f.name), hints[f.name], _join(path, f.name))
                  for f in dataclasses.fields(cls) if f.init}
        try:
            return cls(**kwargs)
        except ValueError as e:
            raise ScenarioError(f"{_failed_path(path, cls, str(e))}: {e}") from None
    origin = typing.get_origin(cls)
    if cls is tuple or origin is tuple:
        args = [a for a in typing.get_args(cls) if a is not Ellipsis]
        elem = args[0] if args else None
        return tuple(from_twin(v, elem) if elem is not None else v for v in obj)
    if cls is list or origin is list:
        list_args = typing.get_args(cls)
        return [from_twin(v, list_args[0]) if list_args else v for v in obj]
    return obj


_ATTRIBUTES = re.compile(r"^Attributes:\s*$")
_ENTRY = re.compile(r"^(\w+(?:\s*,\s*\w+)*)\s*:\s*(.*)$")


@functools.lru_cache(maxsize=None)
def field_docs(cls: type) -> dict[str, str]:
    """``{field: text}`` from the ``Attributes:`` section of dataclass ``cls``'s docstring: one
    entry per field, ``name: text``, continuation lines (and blank lines within an entry)
    indented deeper; the section ends at the first line indented no deeper than its heading.
    An entry may name several fields (``b, h: width and thickness [m]``): each gets its text,
    followed by the names it shares it with. A field without an entry is absent."""
    lines = inspect.cleandoc(cls.__doc__ or "").splitlines()
    entries: list[list[Any]] = []   # [[names], text]
    current: list[Any] | None = None
    base: int | None = None
    inside = False
    for line in lines:
        if not inside:
            inside = bool(_ATTRIBUTES.match(line))
            continue
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip())
        if indent == 0:   # the next section (or text) of the docstring
            break
        if base is None:
            base = indent
        m = _ENTRY.match(line.strip())
        if indent == base and m:
            current = [[n.strip() for n in m.group(1).split(",")], m.group(2).strip()]
            entries.append(current)
        elif indent > base and current is not None:
            current[1] = f"{current[1]} {line.strip()}".strip()
        else:
            break
    docs: dict[str, str] = {}
    for names, text in entries:
        for name in names:
            docs[name] = text if len(names) == 1 else f"{text} ({', '.join(names)})"
    return docs


def _field_type(cls: Any, name: str) -> type | None:
    """The dataclass type of field ``name`` of ``cls`` (Optional unwrapped), else None."""
    if not _is_dataclass_type(cls):
        return None
    tp = typing.get_type_hints(cls).get(name)
    if _is_union(tp):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        tp = inner[0] if len(inner) == 1 else None
    return tp if _is_dataclass_type(tp) else None


_KEY = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z_]\w*):(?: |$)")


def _commented(text: str, schema: type, width: int = 100) -> str:
    """``text`` (``yaml_dump_typed`` block YAML of ``schema``) with each key's ``field_docs`` as a
    comment above it, at the key's indentation."""
    out: list[str] = []
    stack: list[tuple[int, type]] = []   # (indent, class of the mapping at that indent)
    for line in text.splitlines():
        m = _KEY.match(line)
        if m:
            indent = len(m.group("indent"))
            while stack and stack[-1][0] >= indent:
                stack.pop()
            owner = stack[-1][1] if stack else schema
            key = m.group("key")
            doc = field_docs(owner).get(key) if _is_dataclass_type(owner) else None
            if doc:
                prefix = " " * indent + "# "
                out += textwrap.wrap(re.sub(r"``([^`]*)``", r"\1", doc), width=width, initial_indent=prefix, subsequent_indent=prefix,
                                     break_on_hyphens=False, break_long_words=False)
            child = _field_type(owner, key)
            if child is not None:
                stack.append((indent, child))
        out.append(line)
    return "\n".join(out) + "\n"


def dump_scenario(scenario: object, *, comments: bool = True, header: str = "") -> str:
    """The YAML text of ``scenario`` (every field, as ``yaml_dump_typed`` writes it), with
    ``comments`` each field's meaning and unit from ``field_docs`` above it, after ``header``
    (lines written as comments)."""
    text = yaml_dump_typed(to_twin(scenario))
    if comments:
        text = _commented(text, type(scenario))
    lead = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    return lead + text


def _join(path: str, key: object) -> str:
    return f"{path}.{key}" if path else str(key)


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses duplicate keys (PyYAML keeps the last one silently)."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if isinstance(key, typing.Hashable) and key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first at line {seen[key] + 1})", key_node.start_mark)
        if isinstance(key, typing.Hashable):
            seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _parse(text: str, what: str) -> Any:
    """The YAML ``text`` parsed (plain data); ``ScenarioError`` with line and column if it is not YAML."""
    try:
        return yaml.load(text, Loader=_StrictLoader)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = " ".join(str(p) for p in (e.context, e.problem) if p)
        raise ScenarioError(f"{what}: not valid YAML{where}: {problem}".replace("\n", " ")) from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"{what}: not valid YAML: {' '.join(str(e).split())}") from None


def _no_field(tp: type, path: str, key: str, fields: list[str], *, dotted: bool = False) -> str:
    """The one message for a key that ``tp`` (at ``path``) has no field of: the closest field
    names (as dotted paths from the root with ``dotted``) and every valid one."""
    close = _closest(key, fields)
    hint = f"did you mean {' or '.join(_join(path, c) if dotted else c for c in close)}? " if close else ""
    owner = f"{path} ({tp.__name__})" if path else tp.__name__
    return f"{owner} has no field {key!r}; {hint}valid: {', '.join(fields)}"


def _closest(key: object, names: Iterable[str]) -> list[str]:
    """Up to three of ``names`` closest to ``key`` (case-insensitive): the "did you mean" list."""
    lower = {n.lower(): n for n in names}
    return [lower[h] for h in difflib.get_close_matches(str(key).lower(), list(lower), n=3, cutoff=0.5)]


def _kind(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return repr(value)


def _check(tp: Any, node: Any, path: str, what: str) -> None:
    """Check the parsed YAML ``node`` against the field type ``tp`` (the real class's hint) at
    ``path``; ``ScenarioError`` naming the dotted path and what was expected."""
    if _is_union(tp):
        if node is None:
            return
        (tp,) = [a for a in typing.get_args(tp) if a is not type(None)]
    if _is_dataclass_type(tp):
        if not isinstance(node, dict):
            raise ScenarioError(f"{what}: {path or 'the root'}: expected a mapping of {tp.__name__} fields, "
                                f"got {_kind(node)}")
        fields = [f.name for f in dataclasses.fields(tp) if f.init]
        hints = typing.get_type_hints(tp)
        for key, sub in node.items():
            if not path and isinstance(key, str) and key.startswith("_"):
                continue   # Drake's reader drops private root keys (anchors, templates)
            if key not in fields:
                raise ScenarioError(f"{what}: {_join(path, key)}: {_no_field(tp, path, key, fields)}")
            _check(hints[key], sub, _join(path, key), what)
        return
    origin = typing.get_origin(tp)
    if tp is tuple or origin is tuple or tp is list or origin is list:
        if not isinstance(node, list):
            raise ScenarioError(f"{what}: {path}: expected a list, got {_kind(node)}")
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        elem = args[0] if args and all(a == args[0] for a in args) else float
        for i, sub in enumerate(node):
            _check(elem, sub, f"{path}[{i}]", what)
        return
    if tp is float:
        ok = isinstance(node, (int, float)) and not isinstance(node, bool)
        if isinstance(node, str):
            try:
                float(node)
                ok = True
            except ValueError:
                ok = False
        if not ok:
            raise ScenarioError(f"{what}: {path}: expected a number, got {_kind(node)}")
    elif tp is int:
        ok = isinstance(node, int) and not isinstance(node, bool)
        ok |= isinstance(node, float) and math.isfinite(node) and node.is_integer()
        if isinstance(node, str):
            try:
                int(node)
                ok = True
            except ValueError:
                ok = False
        if not ok:
            raise ScenarioError(f"{what}: {path}: expected an integer, got {_kind(node)}")
    elif tp is bool:
        if not (isinstance(node, bool) or node in ("true", "false")):
            raise ScenarioError(f"{what}: {path}: expected true or false, got {_kind(node)}")
    elif tp is str:
        if not isinstance(node, str):
            raise ScenarioError(f"{what}: {path}: expected a string, got {_kind(node)}")


def _read(schema: type, document: Any, default: Any, what: str) -> Any:
    """Merge the parsed, checked ``document`` (a mapping) into the twin ``default``."""
    _check(schema, document, "", what)
    try:
        return yaml_load_typed(schema=twin(schema), data=yaml.safe_dump(document), defaults=default)
    except (RuntimeError, TypeError, ValueError) as e:   # not expected after _check: named as well as Drake can
        raise ScenarioError(f"{what}: {' '.join(str(e).split())}") from None


def _build(schema: type, value: Any, what: str) -> Any:
    try:
        return from_twin(value, schema)
    except ScenarioError as e:
        raise ScenarioError(f"{what}: {e}") from None


def _field_paths(cls: type, prefix: str = "") -> list[str]:
    hints = typing.get_type_hints(cls)
    out: list[str] = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        tp = hints[f.name]
        if _is_union(tp):
            inner = [a for a in typing.get_args(tp) if a is not type(None)]
            tp = inner[0] if len(inner) == 1 else tp
        if _is_dataclass_type(tp):
            out += _field_paths(tp, f"{prefix}{f.name}.")
        else:
            out.append(f"{prefix}{f.name}")
    return out


def apply_overrides(schema: type, value: Any, overrides: Iterable[Override]) -> Any:
    """Apply ``["path=value", ...]`` to the twin ``value`` of ``schema``; returns the new twin,
    checked by building the scenario after each override (an error names that override).

    ``path`` is a dotted field path (``ball.K_H``); ``value`` is YAML (``300``, ``[0.45, 3.5]``,
    ``true``, ``null``). An override may also be a pair ``(label, "path=value")``, ``label``
    naming it in errors (the CLI's shortcut options: ``--duration -1``).
    """
    for item in overrides:
        label, item = item if isinstance(item, tuple) else (f"--set {item}", item)
        path, sep, raw = item.partition("=")
        path = path.strip()
        if not sep or not path:
            raise ScenarioError(f"--set {item!r} must be PATH=VALUE (e.g. ball.K_H=300)")
        keys = path.split(".")
        _check_path(schema, keys, label)
        doc = _parse(raw, f"{label}: the value of {path}") if raw.strip() else None
        for k in reversed(keys):
            doc = {k: doc}
        value = _read(schema, doc, value, label)
        _build(schema, value, label)
    return value


def _check_path(schema: type, keys: list[str], label: str) -> None:
    """``ScenarioError`` unless ``keys`` is a field path of ``schema``; names the first wrong key,
    its parent and the closest valid names."""
    cls: Any = schema
    done: list[str] = []
    for key in keys:
        tp = cls if _is_dataclass_type(cls) else None
        if tp is None:
            raise ScenarioError(f"{label}: unknown path {'.'.join(keys)}: {'.'.join(done)} is not a group of fields")
        fields = [f.name for f in dataclasses.fields(tp) if f.init]
        if key not in fields:
            raise ScenarioError(f"{label}: unknown path {'.'.join(keys)}: "
                                f"{_no_field(tp, '.'.join(done), key, fields, dotted=True)}")
        done.append(key)
        hint_t = typing.get_type_hints(tp)[key]
        if _is_union(hint_t):
            inner = [a for a in typing.get_args(hint_t) if a is not type(None)]
            hint_t = inner[0] if len(inner) == 1 else hint_t
        cls = hint_t


def load_scenario(schema: type[_S], path: str | os.PathLike[str] | None = None,
                  overrides: Iterable[Override] = ()) -> _S:
    """The scenario of type ``schema``: its defaults, then the YAML file ``path`` (fields it sets
    replace the defaults), then the ``overrides`` (``"path=value"`` strings), validated.

    Raises ``ScenarioError`` (a ValueError) naming the file or override and the problem.
    """
    value = to_twin(schema())
    if path is not None:
        what = f"--scenario {path}"
        p = Path(path)
        if p.is_dir():
            raise ScenarioError(f"{what}: is a directory, not a YAML file")
        if not p.is_file():
            raise ScenarioError(f"{what}: no such file")
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise ScenarioError(f"{what}: cannot read it ({getattr(e, 'strerror', None) or e})") from None
        document = _parse(text, what)
        if document is None:
            raise ScenarioError(f"{what}: the file is empty; a scenario file is a YAML mapping of fields "
                                f"(e.g. 'python -m diagrams scenario COMMAND' prints one)")
        if not isinstance(document, dict):
            raise ScenarioError(f"{what}: the file holds {_kind(document)}, not a mapping of {schema.__name__} fields")
        value = _read(schema, document, value, what)
        _build(schema, value, what)
    value = apply_overrides(schema, value, overrides)
    return _build(schema, value, "scenario")


def scenario_files() -> dict[str, Path]:
    """The shipped scenario files ``{name: path}`` of this package folder."""
    root = Path(str(importlib.resources.files(__name__)))
    return {p.stem: p for p in sorted(root.glob("*.yaml"))}
