"""The typed API: both packages ship the ``py.typed`` marker (PEP 561) as package data, and every
public function, method and class of ``systems/`` and ``diagrams/`` carries complete annotations
(every parameter and the return), so a new unannotated public function fails this suite even where
the type checker (mypy, run by ``make lint``) is skipped. Exempt, until they are annotated: the
modules of pyproject.toml's mypy override with ``ignore_errors`` (read from there, the one list of
them). Read from the source (``ast``): no import, milliseconds. Public: a name without a leading
underscore in a module without one, at module level or in a public class (``__init__`` and
``__call__`` count as public)."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TYPED_PACKAGES = ("systems", "diagrams")
PUBLIC_DUNDERS = ("__init__", "__call__")


def _not_yet_annotated() -> list[str]:
    """The modules of pyproject.toml's mypy override with ``ignore_errors`` (the parts not yet
    annotated and type-clean): the one list of them, which this suite and mypy both read. Names
    as mypy takes them: ``a.b`` is the module, ``a.b.*`` it and every module below it."""
    import tomllib
    overrides = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"].get("overrides", [])
    names = []
    for o in overrides:
        if o.get("ignore_errors"):
            names += [o["module"]] if isinstance(o["module"], str) else list(o["module"])
    return names


def _module_of(f: Path) -> str:
    parts = list(f.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _excluded(module: str, patterns: list[str]) -> bool:
    return any(module == p or (p.endswith(".*") and (module == p[:-2] or module.startswith(p[:-1])))
               for p in patterns)


def _public_modules(pkg: str) -> list[Path]:
    return sorted(f for f in (ROOT / pkg).rglob("*.py")
                  if not any(p.startswith("_") and p not in ("__init__.py", "__main__.py")
                             for p in f.relative_to(ROOT).parts))


def annotated_modules(pkg: str) -> list[Path]:
    """The public modules of ``pkg`` that must be fully annotated: all but those not yet
    annotated (``_not_yet_annotated``)."""
    skip = _not_yet_annotated()
    return [f for f in _public_modules(pkg) if not _excluded(_module_of(f), skip)]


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


def test_the_exclusions_name_modules_that_exist():
    """Each module the override exempts is a module of the two packages (a renamed or deleted
    module leaves no stale exemption behind), and no pattern exempts a whole package (``systems.*``
    would silently exempt everything)."""
    modules = {_module_of(f) for pkg in TYPED_PACKAGES for f in _public_modules(pkg)}
    for name in _not_yet_annotated():
        assert name.split(".")[0] in TYPED_PACKAGES and name not in {f"{p}.*" for p in TYPED_PACKAGES}, name
        assert (name[:-2] if name.endswith(".*") else name) in modules, f"{name}: no such module"


def test_the_exclusion_rule():
    assert _excluded("diagrams.cli", ["diagrams.cli"])
    assert not _excluded("diagrams.cli2", ["diagrams.cli"])
    assert not _excluded("diagrams", ["diagrams.cli"])
    assert _excluded("diagrams.dribbling.arm", ["diagrams.dribbling.*"])
    assert _excluded("diagrams.dribbling", ["diagrams.dribbling.*"])
    assert not _excluded("diagrams.dribblingx", ["diagrams.dribbling.*"])
    assert _module_of(ROOT / "diagrams" / "dribbling" / "__init__.py") == "diagrams.dribbling"


@pytest.mark.parametrize("pkg", TYPED_PACKAGES)
def test_every_public_function_is_annotated(pkg):
    found = {str(f.relative_to(ROOT)): u for f in annotated_modules(pkg) if (u := unannotated(f.read_text()))}
    assert not found, f"public functions without complete annotations: {found}"


@pytest.mark.parametrize("pkg", TYPED_PACKAGES)
def test_the_package_ships_py_typed(pkg):
    import tomllib
    assert (ROOT / pkg / "py.typed").is_file()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "py.typed" in data.get(pkg, [])
