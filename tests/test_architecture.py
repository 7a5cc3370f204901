"""House rules of the layout (docs/architecture.md): an acyclic import graph of the project's
modules (function-local imports included), no LeafSystem defined in ``diagrams/``, notebooks
committed without outputs."""
import ast
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("systems", "diagrams", "urdf")


def _modules() -> dict:
    mods = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            parts = f.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            mods[name] = f
    return mods


def _import_graph() -> dict:
    """module -> the project modules it imports anywhere in its source (top level or local)."""
    mods = _modules()

    def owner(target):
        while target and target not in mods:
            target = target.rpartition(".")[0]
        return target

    graph = {}
    for name, path in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            for t in targets:
                if t.split(".")[0] in PACKAGES:
                    o = owner(t)
                    if o and o != name:
                        deps.add(o)
        graph[name] = deps
    return graph


def _find_cycle(graph):
    state, stack = {}, []

    def visit(u):
        state[u] = 1
        stack.append(u)
        for v in sorted(graph.get(u, ())):
            if state.get(v) == 1:
                return stack[stack.index(v):] + [v]
            if v not in state:
                found = visit(v)
                if found:
                    return found
        stack.pop()
        state[u] = 2
        return None

    for u in sorted(graph):
        if u not in state:
            found = visit(u)
            if found:
                return found
    return None


def test_cycle_finder_finds_a_planted_cycle():
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_import_graph_is_acyclic():
    graph = _import_graph()
    assert len(graph) > 40
    assert _find_cycle(graph) is None


def test_systems_never_import_diagrams():
    bad = {m: sorted(d for d in deps if d.startswith("diagrams")) for m, deps in _import_graph().items()
           if m.startswith("systems")}
    assert not {m: d for m, d in bad.items() if d}


def test_no_leaf_system_is_defined_in_diagrams():
    found = []
    for path in (ROOT / "diagrams").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                bases = {ast.unparse(b) for b in node.bases}
                if any("LeafSystem" in b or "Diagram" == b for b in bases):
                    found.append(f"{path.relative_to(ROOT)}:{node.name}")
    assert not found


def test_notebooks_are_committed_without_outputs():
    notebooks = sorted((ROOT / "notebooks").glob("*.ipynb"))
    assert notebooks
    with_outputs = [p.name for p in notebooks
                    if any(c.get("outputs") or c.get("execution_count")
                           for c in json.loads(p.read_text())["cells"] if c["cell_type"] == "code")]
    assert not with_outputs, f"clear the outputs of {with_outputs} before committing"
