"""``.. scenario-reference::``: every scenario field of every CLI command, generated.

The scenarios are the dataclasses the CLI runs (``diagrams.cli.COMMANDS``); the generator walks
their fields and the parameter classes nested in them and writes, per class, a table of every
field: its ``--set`` name, type, default, unit, valid range and description.

* type and default: the dataclass itself (a nested class's default names the fields whose
  value in that scenario differs from the class's own default);
* unit and description: the class docstring's ``Attributes:`` section as
  ``diagrams.scenarios.field_docs`` reads it (the parser of the scenario files' comments: one
  source, one parser); the unit is the entry's bracket (``name: text [unit] ...``; ``a, b: ...
  [u1, u2]`` gives each name its unit); a field whose entry states no unit shows "–" (and the
  page says how many do);
* range: the validation itself. Each class is constructed once with its defaults while the
  checks of ``systems.common.validation`` (``require_range``, ``require_positive``,
  ``require_int``, ``require_choice``, ``require_vector``) record the bounds they are called with
  for ``Class.field``; a field no such check covers shows its type's rule only ("any" for a
  float: finite, magnitude within the bounds of ``check_fields``).
"""
from __future__ import annotations

import contextlib
import dataclasses
import importlib
import inspect
import math
import re
import sys
import types
import typing

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

RECORDED = ("require_range", "require_positive", "require_int", "require_choice", "require_vector")


# ---- the type tree -------------------------------------------------------------------------------

def _strip_optional(tp):
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return tp, False


def is_struct(tp) -> bool:
    return dataclasses.is_dataclass(tp) and isinstance(tp, type)


def fields_of(cls) -> list:
    """``[(name, type)]`` of a dataclass (its init fields)."""
    hints = typing.get_type_hints(cls)
    return [(f.name, hints[f.name]) for f in dataclasses.fields(cls) if f.init]


def nested_classes(cls) -> list:
    """The struct types a field of ``cls`` holds (directly, in an Optional, or in a tuple/list)."""
    out = []
    for _, tp in fields_of(cls):
        tp, _ = _strip_optional(tp)
        for t in (tp, *typing.get_args(tp)):
            if is_struct(t) and t not in out:
                out.append(t)
    return out


def walk(roots) -> list:
    """Every struct class reachable from ``roots`` (roots first, then in discovery order)."""
    seen = []
    todo = list(roots)
    while todo:
        cls = todo.pop(0)
        if cls in seen:
            continue
        seen.append(cls)
        todo += nested_classes(cls)
    return seen


def type_name(tp) -> str:
    tp, optional = _strip_optional(tp)
    origin = typing.get_origin(tp)
    if origin in (tuple, list):
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        inner = ", ".join(type_name(a) for a in args) if args else ""
        text = f"list of {inner}" if inner else "list"
    elif isinstance(tp, type):
        text = tp.__name__
    else:
        text = str(tp).replace("typing.", "")
    return f"{text} or null" if optional else text


# ---- units and descriptions from the docstring ------------------------------------------------------

UNIT = re.compile(r"\[(1|[^\[\]]*[A-Za-z][^\[\]]*)\]")


def _units(text: str) -> list:
    """The bracketed units of ``text`` (``[m/s]``, and ``[1]`` for a dimensionless quantity, the SI
    way of writing it; not citations ``[20]`` or ranges ``[0, 1]``)."""
    out = []
    for m in UNIT.finditer(text):
        u = m.group(1).strip()
        if (u != "1" and re.fullmatch(r"[\d\s.,+\-eE]*", u)) or "``" in u:
            continue
        if u not in out:
            out.append(u)
    return out


def docstring_fields(cls) -> dict:
    """``{field: (unit or None, description)}`` of dataclass ``cls``: the descriptions are
    ``diagrams.scenarios.field_docs`` (the ``Attributes:`` section, read by the same parser as the
    YAML comments), the units the bracketed ones of each description. An entry shared by several
    fields (``field_docs`` appends their names, ``(a, b)``) whose one bracket lists a unit per
    name (``[u1, u2]``) gives each field its own."""
    from diagrams.scenarios import field_docs

    out = {}
    for name, text in field_docs(cls).items():
        text = " ".join(text.split())
        units = _units(text)
        group = re.search(r"\(([\w, ]+)\)$", text)
        keys = [k.strip() for k in group.group(1).split(",")] if group else [name]
        if name in keys and len(keys) > 1 and len(units) == 1 and len(units[0].split(",")) == len(keys):
            unit = units[0].split(",")[keys.index(name)].strip()
        else:
            unit = ", ".join(units) if units else None
        out[name] = (unit, text)
    return out


# ---- ranges from the validation ------------------------------------------------------------------

def _interval(lo, hi, lo_open=False, hi_open=False, integer=False) -> str:
    if lo is None and hi is None:
        return "integer" if integer else "any"
    fmt = (lambda v: str(v)) if integer else (lambda v: f"{v:g}")
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    text = f"{left}{'-inf' if lo is None else fmt(lo)}, {'inf' if hi is None else fmt(hi)}{right}"
    return f"integer in {text}" if integer else text


@contextlib.contextmanager
def recording(log: dict):
    """Patch the checks of ``systems.common.validation`` wherever they are imported, so that a
    call ``require_*("Class.field", ...)`` records its range in ``log["Class.field"]``."""
    from systems.common import validation as V

    originals = {n: getattr(V, n) for n in RECORDED}
    depth = [0]

    def wrap(name, fn):
        def recorder(label, value, *args, **kw):
            if depth[0] == 0 and isinstance(label, str):
                key = re.sub(r"\[\d+\]$", "", label.split(" ")[0])
                if name == "require_positive":
                    text = "(0, inf)"
                elif name == "require_range":
                    lo, hi = (list(args) + [None, None])[:2]
                    lo, hi = kw.get("lo", lo), kw.get("hi", hi)
                    text = _interval(lo, hi, kw.get("lo_open", False), kw.get("hi_open", False))
                elif name == "require_int":
                    lo, hi = (list(args) + [None, None])[:2]
                    text = _interval(kw.get("lo", lo), kw.get("hi", hi), integer=True)
                elif name == "require_choice":
                    choices = kw.get("choices", args[0] if args else ())
                    text = "one of " + ", ".join(f"``{c}``" for c in choices)
                else:   # require_vector(name, value, size, lo, hi)
                    a = list(args) + [None] * 3
                    size, lo, hi = kw.get("size", a[0]), kw.get("lo", a[1]), kw.get("hi", a[2])
                    text = (f"{size} values" if size else "values")
                    if lo is not None or hi is not None:
                        text += " in " + _interval(lo, hi, kw.get("lo_open", False), kw.get("hi_open", False))
                if log.get(key) in (None, "integer", "values"):   # check_fields' bare type check comes first
                    log[key] = text
            depth[0] += 1
            try:
                return fn(label, value, *args, **kw)
            finally:
                depth[0] -= 1
        return recorder

    wrappers = {n: wrap(n, f) for n, f in originals.items()}
    patched = []
    for mod in list(sys.modules.values()):
        if not getattr(mod, "__name__", "").startswith(("systems", "diagrams")):
            continue
        for n, f in originals.items():
            if getattr(mod, n, None) is f:
                setattr(mod, n, wrappers[n])
                patched.append((mod, n, f))
    try:
        yield
    finally:
        for mod, n, f in patched:
            setattr(mod, n, f)


def _choices_by_probe(cls, name: str) -> str | None:
    """The choices of a text field whose class checks them by hand: the class is built with a value
    no choice has, and the choices are read from the ``ValueError`` ("... is not one of (...)")."""
    import ast

    try:
        dataclasses.replace(cls(), **{name: "\u2400not-a-choice"})
    except ValueError as e:
        text = str(e)
        m = re.search(r"(?:one of|selection of) (\(.*?\)|\[.*?\])", text)
        if m:
            try:
                return "one of " + ", ".join(f"``{c}``" for c in ast.literal_eval(m.group(1)))
            except (ValueError, SyntaxError):
                return None
        m = re.search(r"must be ((?:'[^']*'(?:, | or )?)+)$", text)   # must be 'a', 'b' or 'c'
        if m:
            return "one of " + ", ".join(f"``{c}``" for c in re.findall(r"'([^']*)'", m.group(1)))
    except Exception:   # the class refuses the probe in another way: no choices to report
        return None
    return None


def ranges_of(classes) -> dict:
    """``{"Class.field": range text}`` recorded while each class is built with its defaults (text
    fields checked by hand are probed for their choices)."""
    log = {}
    with recording(log):
        for cls in classes:
            cls()
    for cls in classes:
        for name, tp in fields_of(cls):
            if _strip_optional(tp)[0] is str and f"{cls.__name__}.{name}" not in log:
                found = _choices_by_probe(cls, name)
                if found:
                    log[f"{cls.__name__}.{name}"] = found
    return log


# ---- rendering ----------------------------------------------------------------------------------

def _cell(text) -> str:
    return " ".join(str(text).split()).replace("|", "\\|") or " "


def _value(v) -> str:
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, str):
        return f'"{v}"'
    return repr(v)


def _struct_values(obj) -> dict:
    return {n: getattr(obj, n) for n, _ in fields_of(type(obj))}


def default_text(value, cls_label) -> str:
    """A field's default: a plain value, or for a nested struct the fields it changes."""
    if value is None:
        return "``null``"
    if is_struct(type(value)):
        base = _struct_values(type(value)())
        changed = [f"{k} = {_value(v)}" for k, v in _struct_values(value).items()
                   if not _equal(v, base[k])]
        link = f":ref:`{type(value).__name__} <{cls_label(type(value))}>`"
        return f"{link} defaults" + (f", except {'; '.join(changed)}" if changed else "")
    if isinstance(value, tuple) and value and all(is_struct(type(v)) for v in value):
        return "[" + ", ".join(type(v).__name__ for v in value) + "]"
    return f"``{_value(value)}``"


def _equal(a, b) -> bool:
    try:
        return bool(a == b)
    except Exception:   # arrays
        return False


def is_quantity(tp) -> bool:
    """Whether a field of type ``tp`` holds a physical quantity that has a unit: a float or a list
    of floats (a flag, a name, a count or a list of names has none)."""
    tp, _ = _strip_optional(tp)
    if typing.get_origin(tp) in (tuple, list):
        return any(is_quantity(a) for a in typing.get_args(tp) if a is not Ellipsis)
    return tp is float


def class_table(cls, ranges: dict, cls_label, path_prefix: str = "") -> tuple[list, int, int]:
    """The field table of ``cls``; also (fields, quantities whose docstring states no unit)."""
    default = cls()
    docs = docstring_fields(cls)
    lines = [".. list-table::", "   :header-rows: 1", "   :widths: 16 12 20 9 14 29", "",
             "   * - field", "     - type", "     - default", "     - unit", "     - range", "     - description"]
    missing = 0
    for name, tp in fields_of(cls):
        unit, text = docs.get(name, (None, ""))
        inner, _ = _strip_optional(tp)
        if is_struct(inner):
            unit, rng = " ", " "
            tname = f":ref:`{inner.__name__} <{cls_label(inner)}>`"
        else:
            if not unit and is_quantity(tp):
                missing += 1
            rng = ranges.get(f"{cls.__name__}.{name}", {int: "integer", bool: "true or false", str: "text"}.get(
                inner, "any"))
            tname = type_name(tp)
        lines += [f"   * - ``{path_prefix}{name}``", f"     - {_cell(tname)}",
                  f"     - {_cell(default_text(getattr(default, name), cls_label))}",
                  f"     - {_cell(unit or '–')}", f"     - {_cell(rng)}", f"     - {_cell(text)}"]
    return lines + [""], len(fields_of(cls)), missing


def _summary(cls) -> str:
    doc = inspect.getdoc(cls) or ""
    first = doc.split("\n\n")[0]
    return " ".join(first.split())


def scenario_classes() -> tuple[list, list]:
    """(the scenario classes of the CLI's commands, every class reachable from them)."""
    from diagrams import cli

    roots = [c.scenario for c in cli.COMMANDS]
    return roots, walk(roots)


def reference_rst() -> list:
    from diagrams import cli

    roots, classes = scenario_classes()
    ranges = ranges_of(classes)

    def label(cls):
        return f"scenario-{cls.__name__}"

    body, n_fields, n_missing = [], 0, 0
    body += ["Scenarios of the commands", "-------------------------", ""]
    for c in cli.COMMANDS:
        title = f"``{c.name}``: ``{c.scenario.__name__}``"
        table, n, m = class_table(c.scenario, ranges, label)
        n_fields, n_missing = n_fields + n, n_missing + m
        body += [f".. _{label(c.scenario)}:", "", title, "~" * len(title), "", _cell(_summary(c.scenario)), "",
                 f"File: ``diagrams/scenarios/{c.name}.yaml``; CLI: :ref:`{c.name} <cli-{c.name}>`.", ""] + table
    body += ["Parameter classes", "-----------------", "",
             "The classes nested in the scenarios; a field ``f`` of a class held by the scenario field ``g`` is "
             "set with ``--set g.f=VALUE``.", ""]
    for cls in classes:
        if cls in roots:
            continue
        title = f"``{cls.__name__}``"
        table, n, m = class_table(cls, ranges, label)
        n_fields, n_missing = n_fields + n, n_missing + m
        where = f" (``{cls.__module__}``)"
        body += [f".. _{label(cls)}:", "", title + where, "~" * len(title + where), "",
                 _cell(_summary(cls)), ""] + table
    head = [f"{len(classes)} classes, {n_fields} fields. Units and descriptions come from the class docstrings, "
            f"ranges from the checks the classes run. Unit 1: a dimensionless quantity; \"–\": a flag, a name "
            f"or a count. Quantities without a stated unit: {n_missing}.", ""]
    return head + body


class ScenarioReference(SphinxDirective):
    has_content = False

    def run(self):
        for cls in scenario_classes()[1]:   # rebuild this page when a scenario's module changes
            path = getattr(sys.modules.get(cls.__module__), "__file__", None)
            if path:
                self.env.note_dependency(path)
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(reference_rst(), source="scenario-reference"), container)
        return container.children


def setup(app):
    importlib.import_module("diagrams.cli")
    app.add_directive("scenario-reference", ScenarioReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
