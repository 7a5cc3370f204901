"""The documentation builds whole: the Sphinx site of ``docs/`` (``make docs``) builds without a
warning and without the network, every public LeafSystem of ``systems/`` appears in the API
reference with its port diagram (the ports of its ``.. pydrake_system::`` block, inputs left,
outputs right), the CLI reference lists every subcommand and option of the parser, the scenario
reference every field of every command's scenario; the README stays a front page whose examples
print what they promise, and no user page carries development history.

The site is built once per session into a temporary folder (about 25 s of CPU, a minute on the
loaded 2-core machine: slow-marked)."""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest
from pydrake.systems.framework import LeafSystem

import systems
from tests.test_system_docs import parse_pydrake_system

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"


def _env() -> dict:
    return dict(os.environ, DRAKE_ALLOW_NETWORK="none", MPLBACKEND="Agg",
                PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built with ``-W --keep-going`` into a temporary folder: (html folder, warnings, result)."""
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_parser")
    pytest.importorskip("bs4")
    tmp = tmp_path_factory.mktemp("docs")
    warnings = tmp / "warnings.txt"
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-E", "-b", "html", "-d", str(tmp / "doctrees"),
         "-w", str(warnings), str(DOCS), str(tmp / "html")],
        cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=900)
    return tmp / "html", warnings.read_text() if warnings.exists() else "", result


def _soup(path: Path):
    from bs4 import BeautifulSoup

    return BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")


def _section(page, label: str):
    """The section that the reST label ``label`` names (Sphinx puts the label's id on a span in it)."""
    node = page.find(id=label)
    return node if node is None or node.name == "section" else node.find_parent("section")


def public_leaf_systems() -> list:
    """Every public LeafSystem class defined in ``systems/`` (as tests/test_system_docs.py finds them)."""
    found = []
    for info in pkgutil.walk_packages(systems.__path__, "systems."):
        mod = importlib.import_module(info.name)
        found += [cls for _, cls in inspect.getmembers(mod, inspect.isclass)
                  if issubclass(cls, LeafSystem) and cls.__module__ == mod.__name__ and not cls.__name__.startswith("_")]
    return sorted(found, key=lambda c: (c.__module__, c.__name__))


@pytest.mark.slow
def test_site_builds_without_warnings(site):
    html, warnings, result = site
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert warnings.strip() == "", warnings
    for page in ("index", "getting-started", "papers/dribbling", "papers/esp", "papers/catching",
                 "capabilities/exact-stability", "capabilities/camera-catching",
                 "capabilities/elastic-arm-dribbling", "capabilities/fault-campaign", "capabilities/dask-sweeps", "capabilities/long-runs",
                 "cli", "scenarios", "output-files", "architecture", "benchmarks", "api/index", "playground",
                 "notebooks/index", *(f"notebooks/{nb.stem}" for nb in NOTEBOOKS)):
        assert (html / f"{page}.html").is_file(), page


@pytest.mark.slow
def test_built_pages_carry_no_history(site):
    """Generated pages too: the API reference (docstrings), the CLI reference (help texts)."""
    html, _, _ = site
    found = []
    for page in sorted(html.rglob("*.html")):
        if page.name in ("genindex.html", "search.html", "py-modindex.html") or "_static" in page.parts:
            continue
        text = _soup(page).find("article").get_text(" ")
        found += [f"{page.relative_to(html)}: ...{text[max(0, m.start() - 60):m.end() + 20]}..."
                  for m in HISTORY.finditer(text)]
    assert not found, "\n".join(found)


@pytest.mark.slow
def test_every_leaf_system_has_its_port_diagram(site):
    html, _, _ = site
    pages = {p: _soup(p) for p in sorted((html / "api" / "generated").glob("*.html"))}
    classes = public_leaf_systems()
    assert len(classes) >= 30
    missing = []
    for cls in classes:
        anchor = f"{cls.__module__}.{cls.__name__}"
        hits = [s.find(id=anchor) for s in pages.values()]
        dt = next((h for h in hits if h is not None), None)
        if dt is None:
            missing.append(f"{anchor}: not in the API reference")
            continue
        block = parse_pydrake_system(cls.__doc__)
        table = dt.find_parent("dl").find("table", class_="pydrake-system", attrs={"data-system": cls.__name__})
        if table is None:
            missing.append(f"{anchor}: no port diagram")
            continue
        inputs = [td.get_text().replace("\u2192", "").strip() for td in table.select("td.port-in")]
        outputs = [td.get_text().replace("\u2192", "").strip() for td in table.select("td.port-out")]
        system = table.find("td", class_="system").get_text().strip()
        if (system, inputs, outputs) != (block["name"], block["input_ports"], block["output_ports"]):
            missing.append(f"{anchor}: diagram {system} {inputs} -> {outputs} differs from its docstring block {block}")
    assert not missing, "\n".join(missing)


@pytest.mark.slow
def test_cli_reference_lists_every_subcommand_and_option(site):
    import argparse

    from diagrams import cli

    html, _, _ = site
    page = _soup(html / "cli.html")
    parser = cli._parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert len(sub.choices) >= 14
    for name, subparser in sub.choices.items():
        section = _section(page, f"cli-{name}")
        assert section is not None, f"subcommand {name} is not in the CLI reference"
        text = section.get_text()
        for action in subparser._actions:
            if isinstance(action, argparse._HelpAction):
                continue   # --help is every command's
            for flag in action.option_strings:
                assert flag in text, f"{name}: option {flag} is not in the CLI reference"


@pytest.mark.slow
def test_scenario_reference_lists_every_field(site):
    from diagrams import cli

    html, _, _ = site
    page = _soup(html / "scenarios.html")
    for command in cli.COMMANDS:
        section = _section(page, f"scenario-{command.scenario.__name__}".lower())
        assert section is not None, f"{command.name}: no table for {command.scenario.__name__}"
        cells = [td.get_text().strip() for td in section.find("table").select("tbody tr td:first-child")]
        assert cells == [f.name for f in dataclasses.fields(command.scenario) if f.init], command.name


# ---- the notebooks -------------------------------------------------------------------------------

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _notebook_pages():
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        return importlib.import_module("notebook_pages")
    finally:
        sys.path.remove(str(DOCS / "_ext"))


@pytest.mark.slow
def test_every_notebook_is_a_page_with_every_cell(site):
    """``make docs`` renders the committed notebooks (source only): every markdown heading and every
    code cell is on its page; the notebook's link to its page is not."""
    import nbformat

    html, _, _ = site
    assert len(NOTEBOOKS) == 5
    index = _soup(html / "notebooks" / "index.html").find("article")
    for path in NOTEBOOKS:
        assert index.find("a", href=f"{path.stem}.html"), f"{path.stem}: not in the notebooks' index"
        article = _soup(html / "notebooks" / f"{path.stem}.html").find("article")
        code = [" ".join(pre.get_text().split()) for pre in article.select("div.highlight-python pre")]
        cells = [c for c in nbformat.read(path, as_version=4).cells if c.source.strip()]
        want = [" ".join(c.source.split()) for c in cells if c.cell_type == "code"]
        assert code == want, f"{path.stem}: the page's code blocks are not the notebook's code cells"
        headings = [h.get_text().rstrip("\u00b6#").strip().replace("\u2019", "'")   # Sphinx's smart quotes
                    for h in article.find_all(["h1", "h2", "h3"])]
        for c in cells:
            for line in c.source.splitlines():
                if c.cell_type == "markdown" and line.startswith("#"):
                    assert line.lstrip("#").strip() in headings, f"{path.stem}: heading {line!r} missing"
        assert "Documentation page:" not in article.get_text()


def test_every_notebook_links_to_its_page():
    import nbformat

    for path in NOTEBOOKS:
        first = nbformat.read(path, as_version=4).cells[0]
        assert first.cell_type == "markdown"
        (line,) = [x for x in first.source.splitlines() if x.startswith("Documentation page:")]
        assert f"(../out/docs/html/notebooks/{path.stem}.html)" in line, path.stem


def test_notebook_page_shows_the_outputs_of_an_executed_copy(tmp_path):
    """With an executed copy, a page carries each cell's outputs (text, tracebacks, images);
    a copy whose code differs from the notebook's is refused as stale."""
    import base64

    import nbformat
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

    pages = _notebook_pages()
    png = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg==")
    source = new_notebook(cells=[new_markdown_cell("# Title\n\nDocumentation page: a link"),
                                 new_code_cell("print('hi')"), new_code_cell("1 + 1"), new_code_cell("plot()")])
    run = nbformat.from_dict(source)
    run.cells[1].outputs = [new_output("stream", name="stdout", text="hi\n")]
    run.cells[2].outputs = [new_output("execute_result", data={"text/plain": "2"}, execution_count=2)]
    run.cells[3].outputs = [new_output("display_data", data={"image/png": base64.b64encode(png).decode(),
                                                             "text/plain": "<Figure>"})]
    copy = tmp_path / "x.ipynb"
    nbformat.write(run, copy)
    used, problem = pages.executed_copy(source, copy)
    assert problem is None
    images = tmp_path / "_outputs"
    images.mkdir()
    text = pages.page(used, "x", images)
    assert "```text\nhi\n```" in text and "```text\n2\n```" in text
    assert "Documentation page" not in text and "<Figure>" not in text
    (image,) = images.glob("*.png")
    assert image.read_bytes() == png and f"](_outputs/{image.name})" in text
    plain = pages.page(source, "x", None)
    assert "```python\nprint('hi')\n```" in plain and "```text" not in plain

    source.cells[1].source = "print('changed')"
    used, problem = pages.executed_copy(source, copy)
    assert used is None and "stale" in problem
    assert pages.executed_copy(source, tmp_path / "missing.ipynb")[0] is None


# ---- the README -----------------------------------------------------------------------------------

def readme_examples() -> list:
    """The Python blocks of the README's "Three examples" section."""
    text = README.read_text()
    section = text.split("## Three examples", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_readme_is_a_front_page():
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    assert "make demo" in text and "make test" in text
    start, end = text.index("<!-- benchmarks:start -->"), text.index("<!-- benchmarks:end -->")
    rows = [line for line in text[start:end].splitlines() if line.startswith("|")][2:]
    assert 1 <= len(rows) <= 8
    image = re.search(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert image and (ROOT / image.group(1)).is_file()
    for link in re.findall(r"\]\((docs/[^)#]+)\)", text):
        assert (ROOT / link).is_file(), link


@pytest.mark.parametrize("index", range(3))
def test_readme_example_prints_a_line(index, tmp_path):
    """Pasted into a script and run from another folder, each example prints one line."""
    code = readme_examples()[index]
    script = tmp_path / "example.py"
    script.write_text(code)
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=_env(), capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = [line for line in result.stdout.splitlines() if line.strip()]
    assert len(lines) == 1 and len(lines[0]) > 20, result.stdout


def test_three_readme_examples():
    assert len(readme_examples()) == 3


# ---- no development history in user docs -----------------------------------------------------------

# "issue 12", "before:", and commit ids: 7-40 hex digits with a digit and a letter, standing alone
# (not the mantissa of 2.027000e-01)
HISTORY = re.compile(r"(?i)\bissue\s+\d+|\bbefore:|(?<![\w.])(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![\w+-]|\.\d)")


def user_pages() -> list:
    generated = (DOCS / "api" / "generated", DOCS / "notebooks")   # written by the build
    pages = [README] + sorted(p for p in DOCS.rglob("*") if p.suffix in (".md", ".rst")
                              and not any(p.is_relative_to(g) for g in generated) and "_build" not in p.parts)
    return [p for p in pages if p.is_file()]


def test_user_docs_carry_no_history():
    found = [f"{p.relative_to(ROOT)}:{i}: {m.group(0)}" for p in user_pages()
             for i, line in enumerate(p.read_text().splitlines(), 1) for m in HISTORY.finditer(line)]
    assert not found, "\n".join(found)


def test_history_pattern_finds_issue_numbers_and_commits():
    assert HISTORY.search("as before issue 17") and HISTORY.search("main at d1823d1")
    assert HISTORY.search("(before: 1.09x)")
    assert HISTORY.search("merged at 2e811a2.") and HISTORY.search("(commit 2e811a2)")
    assert not HISTORY.search("K_H = 1000 N/m, 1e100, dead beef, 0.5311, 2.027000e-01, 5.000000e+01")


def test_every_quantity_of_every_scenario_states_its_unit():
    """A float field of any class a scenario reaches names its unit in its docstring entry
    (``[m/s]``; ``[1]`` when dimensionless), so the scenario reference never shows a bare number."""
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        ref = importlib.import_module("scenario_reference")
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    _, classes = ref.scenario_classes()
    missing = [f"{cls.__module__}.{cls.__name__}.{name}" for cls in classes
               for name, tp in ref.fields_of(cls)
               if ref.is_quantity(tp) and not ref.docstring_fields(cls).get(name, (None, ""))[0]]
    assert not missing, f"quantities without a unit in their docstring: {missing}"
    assert ref._units("restitution [1], in (0, 1) [20]") == ["1"]
