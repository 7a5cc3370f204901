"""The API reference, generated from the packages at build time.

At ``builder-inited`` this extension writes one page per package of ``systems`` and
``diagrams`` (found with ``pkgutil``, so a new module or subpackage gets its place without
editing the docs) into ``api/generated/`` (not committed). Each page holds the package's
docstring and, per module of the package, a section with ``automodule`` of its members: the
classes, functions and dataclasses with their docstrings (napoleon reads their Google-style
sections); every LeafSystem's ``.. pydrake_system::`` block is drawn by ``pydrake_system.py``.
"""
from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

PACKAGES = ("systems", "diagrams")
#: modules that are entry points, not API
SKIP = {"diagrams.__main__"}
OUT = Path("api") / "generated"


def packages_and_modules(root: str) -> dict:
    """``{package: [its direct modules]}`` for ``root`` and every subpackage (sorted)."""
    pkg = importlib.import_module(root)
    out = {root: []}
    for info in pkgutil.walk_packages(pkg.__path__, root + "."):
        if info.name in SKIP:
            continue
        parent = info.name.rsplit(".", 1)[0]
        if info.ispkg:
            out.setdefault(info.name, [])
        else:
            out.setdefault(parent, []).append(info.name)
    return {k: sorted(v) for k, v in sorted(out.items())}


def page(package: str, modules: list) -> str:
    title = f"``{package}``"
    lines = [f".. _api-{package}:", "", title, "=" * len(title), "",
             f".. automodule:: {package}", "   :no-members:", ""]
    for mod in modules:
        sub = f"``{mod}``"
        lines += [sub, "-" * len(sub), "", f".. automodule:: {mod}", "   :members:", "   :show-inheritance:", ""]
    return "\n".join(lines)


def write_pages(app) -> None:
    root = Path(app.srcdir) / OUT
    root.mkdir(parents=True, exist_ok=True)
    wanted = {}
    for top in PACKAGES:
        for package, modules in packages_and_modules(top).items():
            wanted[f"{package}.rst"] = page(package, modules)
    for old in root.glob("*.rst"):
        if old.name not in wanted:
            old.unlink()
    for name, text in wanted.items():
        path = root / name
        if not path.exists() or path.read_text() != text:   # unchanged pages keep their mtime
            path.write_text(text)


def setup(app):
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
