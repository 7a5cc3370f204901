"""The project's docstrings are plain text that reads well in ``help()`` and in an editor; this
``autodoc-process-docstring`` hook (run after napoleon) turns its three habits into valid
reStructuredText, so the API reference renders them and the build stays free of warnings:

1. math written with bars, ``|F|`` or ``|e1| <= 5 cm``: reST reads ``|name|`` as a substitution,
   which the project never uses, so every ``|`` outside inline literals is escaped;
2. port lists, the ``Input ports:`` / ``Output ports:`` blocks of the LeafSystems, whose entries
   start with the port name in double backquotes: each entry becomes a bullet (its
   hanging-indented lines its continuation);
3. hanging indents: a line indented under the middle of a paragraph continues that paragraph,
   and a block that ends without a blank line before the text that follows gets one.

Literal blocks (after ``::``), directive bodies (``.. pydrake_system::``) and doctest lines are
left as they are.
"""
from __future__ import annotations

import re

LITERAL = re.compile(r"(``.+?``)")
BULLET = re.compile(r"(``|input\s+``|output\s+``)")
PORT_TERM = re.compile(r"(?i)[\w ]*\bports?\b.*:$")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _escape(text: str) -> str:
    parts = LITERAL.split(text)
    return "".join(p if p.startswith("``") and p.endswith("``") and len(p) >= 4
                   else re.sub(r"(?<!\\)\|", r"\\|", p) for p in parts)


def _protected(lines: list) -> list:
    """Per line: True inside a literal block or a directive body (and for doctest lines)."""
    out, block = [], None
    for line in lines:
        stripped = line.strip()
        if block is not None and (not stripped or _indent(line) > block):
            out.append(True)
            continue
        block = None
        out.append(stripped.startswith(">>>"))
        if stripped.endswith("::") or stripped.startswith(".. "):
            block = _indent(line)
    return out


def escape_bars(lines: list) -> list:
    prot = _protected(lines)
    return [line if p or "|" not in line else _escape(line) for line, p in zip(lines, prot)]


def bulletise(lines: list) -> list:
    """Port lists: the body under a term line whose lines start with ````name```` -> bullets."""
    prot = _protected(lines)
    out = list(lines)
    i = 0
    while i < len(lines):
        if prot[i] or not lines[i].strip():
            i += 1
            continue
        d = _indent(lines[i])
        j = i + 1
        if PORT_TERM.match(lines[i].strip()) and j < len(lines) and lines[j].strip() and not prot[j] \
                and _indent(lines[j]) > d and BULLET.match(lines[j].lstrip()):
            body = _indent(lines[j])
            k = j
            while k < len(lines) and lines[k].strip() and not prot[k] and _indent(lines[k]) >= body:
                text = lines[k].lstrip()
                if _indent(lines[k]) == body and BULLET.match(text):
                    out[k] = " " * body + "- " + text
                else:
                    out[k] = " " * (body + 2) + text
                k += 1
            i = k
            continue
        i += 1
    return out


ITEM = re.compile(r"(?:[-*+]\s|\d+[.)]\s|\(\w+\)\s|#\.\s|:[^:\s][^:]*:(?:\s|$))")
BULLET_ITEM = re.compile(r"[-*+]\s")
FIELD = re.compile(r":[^:\s][^:]*:(?:\s|$)")


def fix_indentation(lines: list) -> list:
    """Hanging indents (see the module docstring), aware of bullet, enumerated and field lists."""
    prot = _protected(lines)
    out = []
    prev = None        # (indent, is_item, starts_paragraph, text) of the previous line of this run
    items = set()      # indents of list items in the current run of non-blank lines
    cont = None        # (from indent, to indent) of a hanging continuation being re-indented
    last_item = None   # text indent of the last bullet or enumerated item of this run
    for line, p in zip(lines, prot):
        if p or not line.strip():
            out.append(line)
            prev, items, cont, last_item = None, set(), None, None
            continue
        ind, text = _indent(line), line.lstrip()
        if cont is not None:
            if ind >= cont[0]:
                out.append(" " * cont[1] + text)
                continue
            cont = None
        start = prev is None
        # a list item starts a paragraph (or follows its siblings); a bullet under a paragraph
        # line of the same indentation starts a list (plain text's habit): it gets the blank line
        item = bool(ITEM.match(text)) and (start or ind in items or (
            bool(BULLET_ITEM.match(text)) and prev is not None and prev[3].endswith(":")))
        if prev is not None:
            p_ind, p_item, p_start, p_text = prev
            if item and ind == p_ind and ind not in items:
                out.append("")
                start = True
            elif not item and ind in items and ind <= p_ind and last_item is not None:
                target = last_item                    # an item's unindented continuation
                cont = (ind, target)
                out.append(" " * target + text)
                prev = (target, False, False, text)
                continue
            elif ind < p_ind:
                if not (item and ind in items):
                    out.append("")            # a block ends: reST needs the blank line
                    items = set()
                    start = True
                    item = bool(ITEM.match(text))
            elif ind > p_ind:
                if p_item and not FIELD.match(p_text):
                    target = p_ind + len(ITEM.match(p_text).group(0))
                    if ind != target:         # a bullet's continuation aligns with its text
                        cont = (ind, target)
                        out.append(" " * target + text)
                        prev = (target, False, False, text)
                        continue
                elif not p_item and not p_start:
                    cont = (ind, p_ind)       # under the middle of a paragraph: it continues it
                    out.append(" " * p_ind + text)
                    continue
                start = True                  # a definition under its term, a field's body
                item = bool(ITEM.match(text))
        if item:
            items.add(ind)
            last_item = None if FIELD.match(text) else ind + len(ITEM.match(text).group(0))
        out.append(line)
        prev = (ind, item, start, text)
    return out


def normalise(lines: list) -> list:
    return fix_indentation(bulletise(escape_bars(lines)))


def _process(app, what, name, obj, options, lines):
    lines[:] = normalise(lines)


def setup(app):
    app.connect("autodoc-process-docstring", _process, priority=600)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
