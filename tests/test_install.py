"""``pip install .`` (not editable) gives a working package: the models are package data.

The project is installed with ``pip install --no-deps --target TMP .`` (its build backend the
pinned setuptools, through ``--build-constraint``); a subprocess started in an empty folder,
with only TMP in front of the test venv's own packages (drake, numpy), loads every URDF
through the installed ``systems.common.models``, builds an arm, and reads a shipped scenario
file.

The packaging tells the truth (issue 17 item 9): ``requires-python`` is the lowest Python
every pinned version supports, read offline from the installed distributions' metadata; the
drake lower bound is the drake the suite runs with; pip and the build backend are pinned and
the Makefile uses them.
"""
import importlib.metadata
import os
import re
import shutil
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.version import Version

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _pins() -> dict:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[name.strip()] = version.strip()
    return pins


def _lowest_minor(spec: SpecifierSet) -> int:
    """The lowest Python 3.x (x = 0 ... 30) that ``spec`` admits."""
    return next(m for m in range(31) if Version(f"3.{m}") in spec)


def _pinned_requires_python() -> dict:
    """{name: Requires-Python} of the pinned versions installed here (offline metadata)."""
    found = {}
    for name, version in _pins().items():
        try:
            dist = importlib.metadata.distribution(name)
        except importlib.metadata.PackageNotFoundError:
            continue
        if Version(dist.version) == Version(version):
            found[name] = dist.metadata.get("Requires-Python") or ""
    return found


def test_requires_python_is_the_lowest_python_of_the_pins():
    declared = SpecifierSet(PYPROJECT["project"]["requires-python"])
    pinned = _pinned_requires_python()
    # the heavy pins are installed in any test venv made from constraints.txt
    assert {"numpy", "matplotlib", "contourpy", "ipython", "drake", "pytest"} <= set(pinned), sorted(pinned)
    needed = max(_lowest_minor(SpecifierSet(rp)) for rp in pinned.values())
    assert _lowest_minor(declared) == needed, (
        f"requires-python {declared} but the pins need 3.{needed}: "
        f"{sorted(n for n, rp in pinned.items() if rp and _lowest_minor(SpecifierSet(rp)) == needed)}")
    for minor in range(needed, sys.version_info.minor + 1):   # every claimed Python up to this one
        bad = [n for n, rp in pinned.items() if Version(f"3.{minor}") not in SpecifierSet(rp)]
        assert not bad, f"Python 3.{minor} is claimed but {bad} refuse it"
    assert PYPROJECT["tool"]["ruff"]["target-version"] == f"py3{needed}"
    assert f"Python >= 3.{needed}" in (ROOT / "README.md").read_text()


def test_drake_lower_bound_is_the_tested_drake():
    (drake,) = [Requirement(r) for r in PYPROJECT["project"]["dependencies"] if Requirement(r).name == "drake"]
    pinned = Version(_pins()["drake"])
    lower = [Version(s.version) for s in drake.specifier if s.operator == ">="]
    assert lower == [Version(f"{pinned.major}.{pinned.minor}")], drake


def test_installer_and_build_backend_are_pinned_and_used():
    pins = _pins()
    assert {"pip", "setuptools"} <= set(pins)
    for req in PYPROJECT["build-system"]["requires"]:
        r = Requirement(req)
        assert r.name in pins and Version(pins[r.name]) in r.specifier, (req, pins.get(r.name))
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"pip install -c constraints\.txt --upgrade pip\b", makefile), "the venv gets the pinned pip"
    assert re.search(r"^PIP := .*-c constraints\.txt --build-constraint constraints\.txt", makefile, re.M), (
        "the isolated build gets the pinned setuptools")
    assert "pip install --upgrade pip" not in makefile

CHECK = textwrap.dedent("""
    import sys
    from pathlib import Path
    target = Path(sys.argv[1]).resolve()
    import systems.common.models as models
    import diagrams.scenarios as scenarios
    assert Path(models.__file__).resolve().is_relative_to(target), models.__file__
    assert models.MODELS_DIR.resolve().is_relative_to(target), models.MODELS_DIR
    from pydrake.multibody.plant import MultibodyPlant
    names = sorted(p.name for p in models.MODELS_DIR.glob("*.urdf"))
    assert len(names) >= 4, names
    for name in names:
        plant = MultibodyPlant(0.0)
        models.add_model(plant, name)
        plant.Finalize()
        assert plant.num_bodies() > 1, name
    from systems.elastic.arm import ElasticJointArm, hasy_arm_params
    ElasticJointArm(hasy_arm_params())
    from diagrams.cli import COMMANDS
    files = scenarios.scenario_files()
    for cmd in COMMANDS:
        assert scenarios.load_scenario(cmd.scenario, files[cmd.name]) == cmd.scenario(), cmd.name
    print("ok", len(names), "models", len(files), "scenarios")
""")


def test_non_editable_install_finds_models_and_scenarios(tmp_path):
    # build from a copy: setuptools builds in the source folder (build/, *.egg-info)
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    for name in ("systems", "diagrams", "urdf"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    target = tmp_path / "site"
    build = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--target", str(target),
                            "--build-constraint", str(ROOT / "constraints.txt"), str(src)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-2000:]
    assert (target / "urdf" / "package.xml").is_file()
    assert not (target / "tests").exists()
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = dict(os.environ, PYTHONPATH=str(target), DRAKE_ALLOW_NETWORK="none")
    # -I would drop PYTHONPATH; -s drops the user site; the editable install's path hook maps
    # the package names to the source tree, so the installed copy must come first on sys.path
    run = subprocess.run([sys.executable, "-s", "-c", CHECK, str(target)], cwd=work, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.startswith("ok")
