"""Sphinx directive ``.. pydrake_system::``: a LeafSystem's ports drawn as a block diagram.

pydrake documents the ports of its own Python systems with a block in the class docstring::

    .. pydrake_system::

        name: HybridBall1D
        input_ports:
        - hand_state
        output_ports:
        - ball_state

and its documentation renders it as the system's box with the inputs on the left and the
outputs on the right. Drake's Sphinx extension that does this is not part of the drake wheel,
so this is the project's own: the block is read as YAML (``name``, ``input_ports``,
``output_ports``; any other key, or a block that is not such a mapping, is an error, which
``-W`` turns into a failed build) and rendered as an HTML table (``pydrake-system``, styled in
``_static/custom.css``); other builders get the block as text.
"""
from __future__ import annotations

import html

import yaml
from docutils import nodes
from docutils.parsers.rst import Directive

KEYS = ("name", "input_ports", "output_ports")


def parse_block(text: str) -> dict:
    """The block's content as ``{"name": str, "input_ports": [str], "output_ports": [str]}``;
    ``ValueError`` when it is not that."""
    data = yaml.safe_load(text)
    if not isinstance(data, dict) or not isinstance(data.get("name"), str):
        raise ValueError("a pydrake_system block is a mapping with a 'name' (and input_ports / output_ports lists)")
    extra = set(data) - set(KEYS)
    if extra:
        raise ValueError(f"unknown keys in the pydrake_system block of {data['name']}: {sorted(extra)}")
    out = {"name": data["name"]}
    for key in KEYS[1:]:
        ports = data.get(key) or []
        if not isinstance(ports, list) or not all(isinstance(p, str) for p in ports):
            raise ValueError(f"{key} of {data['name']} must be a list of port names")
        out[key] = ports
    return out


def render_html(block: dict) -> str:
    """The system as a table: input ports (with arrows into the box) | the box | output ports."""
    def column(ports, side):
        rows = "".join(
            f'<tr><td class="port port-{side}">'
            + (f"{html.escape(p)}&nbsp;&rarr;" if side == "in" else f"&rarr;&nbsp;{html.escape(p)}")
            + "</td></tr>" for p in ports)
        return f'<table class="ports ports-{side}">{rows}</table>'

    name = html.escape(block["name"])
    return (f'<div class="pydrake-system-wrap"><table class="pydrake-system" data-system="{name}" '
            f'data-inputs="{len(block["input_ports"])}" data-outputs="{len(block["output_ports"])}"><tr>'
            f'<td class="inputs">{column(block["input_ports"], "in")}</td>'
            f'<td class="system">{name}</td>'
            f'<td class="outputs">{column(block["output_ports"], "out")}</td>'
            f"</tr></table></div>")


def render_text(block: dict) -> str:
    ins = ", ".join(block["input_ports"]) or "-"
    outs = ", ".join(block["output_ports"]) or "-"
    return f"{ins} -> [{block['name']}] -> {outs}"


class PydrakeSystem(Directive):
    has_content = True

    def run(self):
        try:
            block = parse_block("\n".join(self.content))
        except (ValueError, yaml.YAMLError) as e:
            raise self.error(f"pydrake_system: {e}") from None
        return [nodes.raw("", render_html(block), format="html"),
                nodes.literal_block(render_text(block), render_text(block), classes=["pydrake-system-text"])]


def _drop_text_in_html(app, doctree, docname):
    """HTML shows the drawing; the plain-text line is for the other builders."""
    if app.builder.format == "html":
        for node in list(doctree.findall(nodes.literal_block)):
            if "pydrake-system-text" in node["classes"]:
                node.parent.remove(node)


def setup(app):
    app.add_directive("pydrake_system", PydrakeSystem)
    app.connect("doctree-resolved", _drop_text_in_html)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
