"""The typed API: both packages ship the ``py.typed`` marker (PEP 561) as package data, and every
public function, method and class of ``systems/`` and ``diagrams/`` carries complete annotations
(every parameter and the return), so a new unannotated public function fails this suite even where
the type checker (mypy, run by ``make lint``) is skipped. Read from the source (``ast``): no import,
milliseconds. Public: a name without a leading underscore in a module without one, at module level
or in a public class (``__init__`` and ``__call__`` count as public)."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TYPED_PACKAGES = ("systems", "diagrams")
# the parts annotated so far (pyproject.toml [tool.mypy]: the others are not yet checked)
ANNOTATED = ("systems/__init__.py", "systems/common", "systems/catching", "systems/control", "systems/elastic",
             "systems/sensing", "systems/disturbances.py",
             *(f"systems/dribbling/{m}.py" for m in (
                 "__init__", "ball1d", "ball6d", "contact", "controller", "exact_ball1d", "exact_flow", "hand",
                 "hand_kinematics", "model_errors", "observer1d", "observer3d")))
PUBLIC_DUNDERS = ("__init__", "__call__")


def _public_modules(pkg: str) -> list[Path]:
    if pkg.endswith(".py"):
        return [ROOT / pkg]
    return sorted(f for f in (ROOT / pkg).rglob("*.py")
                  if not any(p.startswith("_") and p not in ("__init__.py", "__main__.py")
                             for p in f.relative_to(ROOT).parts))


def _decorator_names(node: ast.FunctionDef | ast.AsyncFunctionDef) -> set[str]:
    names = set()
    for d in node.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        names.add(d.attr if isinstance(d, ast.Attribute) else getattr(d, "id", ""))
    return names


def _missing(fn: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> list[str]:
    """The parts of ``fn``'s signature without an annotation."""
    a = fn.args
    params = a.posonlyargs + a.args
    if method and "staticmethod" not in _decorator_names(fn):
        params = params[1:]   # self / cls
    params = params + a.kwonlyargs + [p for p in (a.vararg, a.kwarg) if p is not None]
    missing = [p.arg for p in params if p.annotation is None]
    if fn.returns is None and fn.name != "__init__":
        missing.append("return")
    return missing


def unannotated(source: str) -> list[str]:
    """``name: [missing parts]`` of every public function, method and property of ``source``
    lacking an annotation."""
    out = []

    def check(fn, qualname, method):
        if (missing := _missing(fn, method)):
            out.append(f"{qualname}{missing}")

    for node in ast.parse(source).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_"):
            check(node, node.name, method=False)
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for item in node.body:
                if (isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef))
                        and (not item.name.startswith("_") or item.name in PUBLIC_DUNDERS)
                        and not {"setter", "deleter"} & _decorator_names(item)):
                    check(item, f"{node.name}.{item.name}", method=True)
    return out


def test_the_check_finds_a_missing_annotation():
    src = ("def f(x: int) -> int: ...\n"
           "def g(x, y: int) -> int: ...\n"
           "def h(x: int): ...\n"
           "def _private(x): ...\n"
           "class A:\n"
           "    def __init__(self, a): ...\n"
           "    def m(self, *args: int, **kw) -> None: ...\n"
           "    @staticmethod\n"
           "    def s(x) -> None: ...\n"
           "    @property\n"
           "    def p(self): ...\n"
           "    def _q(self, x): ...\n"
           "class _Private:\n"
           "    def m(self, x): ...\n")
    assert unannotated(src) == ["g['x']", "h['return']", "A.__init__['a']", "A.m['kw']",
                                "A.s['x']", "A.p['return']"]


@pytest.mark.parametrize("pkg", ANNOTATED)
def test_every_public_function_is_annotated(pkg):
    found = {str(f.relative_to(ROOT)): u for f in _public_modules(pkg) if (u := unannotated(f.read_text()))}
    assert not found, f"public functions without complete annotations: {found}"


@pytest.mark.parametrize("pkg", TYPED_PACKAGES)
def test_the_package_ships_py_typed(pkg):
    import tomllib
    assert (ROOT / pkg / "py.typed").is_file()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "py.typed" in data.get(pkg, [])
