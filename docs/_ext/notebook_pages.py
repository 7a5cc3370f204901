"""The notebooks (``notebooks/*.ipynb``) as pages of the site, converted with ``nbformat``.

At ``builder-inited`` this extension writes one MyST page per notebook, and an index of them,
into ``notebooks/`` of the source folder (generated, not committed): the markdown cells as they
are, the code cells as Python blocks. The notebooks are committed without outputs and running
them takes minutes, so ``make docs`` renders their source only. With the configuration value
``notebooks_executed`` (or the environment variable ``DOCS_NOTEBOOKS_EXECUTED``) naming a folder
of executed copies (``make notebooks`` writes them to ``out/notebooks``; ``make docs-notebooks``
runs both), each page shows its notebook's outputs too: text and tracebacks as text blocks,
images as figures (written next to the page), a cell's richest format first (PNG, then plain
text). An executed copy whose code cells differ from the committed notebook's is stale and not
used (a build warning: ``make notebooks`` again), and so is a missing one.

Each notebook's first markdown cell ends with a line ``Documentation page: ...`` that links the
notebook to its page; the page leaves that line out (it would link to itself).

No Jupyter machinery runs here (no kernel, no myst-nb): nothing needs the network.
"""
from __future__ import annotations

import base64
import os
import re
from pathlib import Path

from sphinx.util import logging

_log = logging.getLogger(__name__)

OUT = Path("notebooks")
#: the line of a notebook's first markdown cell that links it to its docs page (not rendered)
SELF_LINK = re.compile(r"^Documentation page:.*$", re.M)
#: text outputs longer than this are cut (progress logs), with a note
MAX_OUTPUT_LINES = 80


def _fence(text: str, info: str) -> str:
    longest = max((len(m) for m in re.findall(r"`+", text)), default=0)
    ticks = "`" * max(3, longest + 1)
    return f"{ticks}{info}\n{text.rstrip()}\n{ticks}"


def _text_block(text: str) -> str:
    lines = text.rstrip("\n").splitlines()
    if len(lines) > MAX_OUTPUT_LINES:
        cut = len(lines) - MAX_OUTPUT_LINES
        lines = lines[:MAX_OUTPUT_LINES] + [f"... ({cut} more lines)"]
    return _fence("\n".join(lines), "text")


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _outputs(cell, stem: str, index: int, images: Path) -> list:
    """The MyST blocks of one executed code cell's outputs (images written into ``images``)."""
    blocks = []
    for k, out in enumerate(cell.get("outputs", [])):
        kind = out.get("output_type")
        if kind == "stream":
            blocks.append(_text_block(out.get("text", "")))
        elif kind == "error":
            blocks.append(_text_block(_ANSI.sub("", "\n".join(out.get("traceback", [])))))
        elif kind in ("display_data", "execute_result"):
            data = out.get("data", {})
            if "image/png" in data:
                name = f"{stem}_{index}_{k}.png"
                (images / name).write_bytes(base64.b64decode(data["image/png"]))
                blocks.append(f"![output of cell {index}]({images.name}/{name})")
            elif "text/plain" in data:
                blocks.append(_text_block(data["text/plain"]))
    return blocks


def page(nb, stem: str, images: Path | None) -> str:
    """The MyST text of notebook ``nb`` (with its outputs when ``images``, their folder, is given)."""
    parts = []
    for i, cell in enumerate(nb.cells):
        source = cell.source
        if cell.cell_type == "markdown":
            if i == 0:
                source = SELF_LINK.sub("", source).rstrip()
            parts.append(source)
        elif cell.cell_type == "code" and source.strip():
            parts.append(_fence(source, "python"))
            if images is not None:
                parts += _outputs(cell, stem, i, images)
    if images is None:
        note = ("This page shows the notebook's source; `make docs-notebooks` builds the site with the "
                "outputs of an executed copy.")
    else:
        note = "This page shows the notebook with the outputs of an executed copy (`make notebooks`)."
    parts.insert(1, f"*`notebooks/{stem}.ipynb`. {note}*")
    return "\n\n".join(parts) + "\n"


def index_page(stems: list, executed: bool) -> str:
    how = ("with the outputs of their executed copies" if executed else
           "as source (they are committed without outputs; `make notebooks` executes them into "
           "`out/notebooks`, `make docs-notebooks` builds this site with those outputs)")
    lines = ["# Notebooks", "",
             f"The project's notebooks (`notebooks/*.ipynb`), one page each, {how}. Open them with "
             "Jupyter to run them; set `NOTEBOOK_FAST=1` for coarse grids and short runs.", "",
             "```{toctree}", ":maxdepth: 1", ""] + stems + ["```", ""]
    return "\n".join(lines)


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:   # unchanged pages keep their mtime
        path.write_text(text)


def executed_copy(nb, copy: Path):
    """``(executed notebook, None)`` if ``copy`` is an executed copy of notebook ``nb`` (the same
    code cells), else ``(None, what is wrong)``."""
    import nbformat

    if not copy.is_file():
        return None, f"no executed copy {copy} (make notebooks)"
    run = nbformat.read(copy, as_version=4)
    if [c.source for c in run.cells if c.cell_type == "code"] != [c.source for c in nb.cells if c.cell_type == "code"]:
        return None, f"{copy} is stale: its code differs from the notebook's (make notebooks again)"
    return run, None


def write_pages(app) -> None:
    import nbformat

    source = Path(app.srcdir).parent / "notebooks"
    root = Path(app.srcdir) / OUT
    root.mkdir(parents=True, exist_ok=True)
    executed = app.config.notebooks_executed or os.environ.get("DOCS_NOTEBOOKS_EXECUTED", "")
    executed = Path(executed).resolve() if executed else None
    images = root / "_outputs"   # the executed copies' images: this build's only
    for old in images.glob("*.png"):
        old.unlink()
    if executed is not None:
        images.mkdir(exist_ok=True)
    stems = []
    for path in sorted(source.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        use = None
        if executed is not None:
            use, problem = executed_copy(nb, executed / path.name)
            if problem:
                _log.warning(f"{problem}: the page of {path.name} shows its source only")
        stems.append(path.stem)
        _write(root / f"{path.stem}.md", page(use or nb, path.stem, images if use is not None else None))
    for old in root.glob("*.md"):
        if old.stem not in stems and old.name != "index.md":
            old.unlink()
    _write(root / "index.md", index_page(stems, executed is not None))


def setup(app):
    app.add_config_value("notebooks_executed", "", "env")
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
