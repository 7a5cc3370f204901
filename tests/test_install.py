"""The package as a user installs it: ``python -m build`` makes an sdist and a wheel (the wheel
from the unpacked sdist, so the sdist is complete), and the wheel, installed into a clean
virtual environment, works from outside the repository: the models and the scenario files are
package data, the public API imports, a scenario from the package runs a short simulation and
the CLI writes its figure.

Offline and without a second drake: the build runs with ``--no-isolation`` (the test extra has
``build`` and the backend's setuptools), and the clean venv (no pip, no packages) sees the
dependencies already installed in the test environment through one ``.pth`` file that names a
folder of links to them: every entry of the test environment's site-packages except this
project's own (its editable install would map ``systems`` and ``diagrams`` back to the source
tree). ``--system-site-packages`` would not do: it exposes the base interpreter's packages, not
the test venv's, where drake is. The wheel is installed with ``pip --python VENV install
--no-index``, so its declared dependencies must be satisfied by what is there; nothing is
downloaded. In CI the test environment is the fresh venv of ``make test``, so the same holds.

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
import sysconfig
import tarfile
import textwrap
import time
import tomllib
import zipfile
from pathlib import Path

import pytest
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


PROJECT = PYPROJECT["project"]["name"].replace("-", "_")

SMOKE = textwrap.dedent("""
    import subprocess, sys
    from pathlib import Path
    venv = Path(sys.argv[1]).resolve()
    import diagrams, systems
    for m in (diagrams, systems):
        assert Path(m.__file__).resolve().is_relative_to(venv), m.__file__
    # the public API (the names the README's examples use)
    from diagrams.catching.monte_carlo import run_success_rates
    from diagrams.catching.throw_and_catch import run_throw_and_catch
    from diagrams.dribbling.elastic_arm import ElasticArmDribbleParams, simulate_elastic_arm_dribbling
    from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
    from diagrams.esp.experiments import run_impact_experiment
    from diagrams.scenarios import load_scenario, scenario_files
    from systems.catching.planner import plan_following_motion
    from systems.common.simulation import SimulatorSettings, make_simulator
    from systems.dribbling.ball1d import BallParams, HybridBall1D
    from systems.dribbling.cycle import analytic_cycle
    from systems.elastic.esp import EspController
    # a scenario from the package data, a short simulation
    s = load_scenario(Dribble1DofScenario, scenario_files()["dribble-1dof"], ["duration=0.3"])
    r = s.simulate()
    assert abs(r.t[-1] - 0.3) < 2e-3 and r.n_floor_impacts + r.contact_start_times.size >= 1, r.t[-1]
    c = analytic_cycle(BallParams(K_H=200.0), s.hand.with_(ramp_duration=0.0))
    assert 0.0 < c.t_separation < s.hand.T
    # the CLI, as a user runs it
    out = Path(sys.argv[2])
    subprocess.run([sys.executable, "-m", "diagrams", "dribble-1dof", "--out", str(out), "--duration", "0.2"],
                   check=True, capture_output=True)
    assert (out / "fig20_dribbling_1dof.png").stat().st_size > 10_000
    print("ok")
""")


def _copy_source(dest: Path) -> Path:
    """The files a release is built from (no build/, *.egg-info or caches in the work tree)."""
    dest.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, dest / name)
    for name in ("systems", "diagrams", "urdf"):
        shutil.copytree(ROOT / name, dest / name, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _dependency_view(dest: Path) -> Path:
    """A folder of links to every entry of this environment's site-packages but this project's."""
    dest.mkdir()
    sites = dict.fromkeys(Path(sysconfig.get_paths()[k]) for k in ("purelib", "platlib"))
    for site in sites:
        for entry in site.iterdir():
            lower = entry.name.lower()
            if PROJECT in lower or lower.startswith(("__editable__", "_distutils_hack", "distutils-precedence")):
                continue
            if not (dest / entry.name).exists():
                (dest / entry.name).symlink_to(entry)
    return dest


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    """``(dist folder, python of a clean venv with the wheel installed)``."""
    tmp = tmp_path_factory.mktemp("release")
    src = _copy_source(tmp / "src")
    dist = tmp / "dist"
    build = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(dist), str(src)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, (build.stdout + build.stderr)[-3000:]
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "shared_dependencies.pth").write_text(f"{_dependency_view(tmp / 'deps')}\n")
    (wheel,) = dist.glob("*.whl")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-index",
                              "--quiet", str(wheel)], capture_output=True, text=True, timeout=600)
    assert install.returncode == 0, install.stderr[-3000:]
    return dist, python


@pytest.mark.slow
def test_build_makes_a_wheel_and_a_complete_sdist(release):
    dist, _ = release
    version = PYPROJECT["project"]["version"]
    (sdist,) = dist.glob("*.tar.gz")
    (wheel,) = dist.glob("*.whl")
    assert sdist.name == f"{PROJECT}-{version}.tar.gz" and wheel.name.startswith(f"{PROJECT}-{version}-py3-none-any")
    scenarios = sorted(p.name for p in (ROOT / "diagrams" / "scenarios").glob("*.yaml"))
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    assert {"pyproject.toml", "README.md", "LICENSE", "urdf/package.xml"} <= names
    assert {f"diagrams/scenarios/{n}" for n in scenarios} <= names
    with zipfile.ZipFile(wheel) as whl:
        names = set(whl.namelist())
    assert {f"diagrams/scenarios/{n}" for n in scenarios} | {"urdf/package.xml"} <= names
    assert {"systems/py.typed", "diagrams/py.typed"} <= names   # typed packages (PEP 561)
    assert not any(n.startswith(("tests/", "benchmarks/", "notebooks/")) for n in names)


@pytest.mark.slow
def test_non_editable_install_finds_models_and_scenarios(release, tmp_path):
    _, python = release
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"DRAKE_ALLOW_NETWORK": "none"}
    run = subprocess.run([str(python), "-I", "-c", CHECK, str(python.parent.parent)], cwd=work, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.startswith("ok")


@pytest.mark.slow
def test_installed_wheel_runs_a_smoke_subset_from_outside_the_repository(release, tmp_path):
    _, python = release
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"DRAKE_ALLOW_NETWORK": "none",
                                                                       "MPLBACKEND": "Agg"}
    run = subprocess.run([str(python), "-I", "-c", SMOKE, str(python.parent.parent), str(work / "out")], cwd=work,
                         env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.strip() == "ok"


def test_make_installs_only_when_the_requirements_change(tmp_path):
    """``make install`` is a stamp file in the venv: it runs pip when the venv is new or
    pyproject.toml / constraints.txt are newer than the last install, and not otherwise."""
    if shutil.which("make") is None:
        pytest.skip("no make")
    for name in ("Makefile", "pyproject.toml", "constraints.txt"):
        shutil.copy(ROOT / name, tmp_path / name)
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").write_text("")

    def plan(target):
        return subprocess.run(["make", "-n", target, "VENV=venv"], cwd=tmp_path, capture_output=True, text=True,
                              check=True).stdout

    def age(path, seconds):
        os.utime(path, (time.time() - seconds, time.time() - seconds))

    for name in ("pyproject.toml", "constraints.txt", "venv/bin/python"):
        age(tmp_path / name, 100)
    assert "pip install" in plan("install") and "pip install" in plan("demo")   # never installed
    (venv / ".installed").write_text("")
    age(venv / ".installed", 50)           # stamps older than now, newer than the requirements
    assert "pip install" not in plan("install") and "pip install" not in plan("demo")
    assert "pip install" in plan("install-test")                              # the test extra is not
    (venv / ".installed-test").write_text("")
    age(venv / ".installed-test", 50)
    assert "pip install" not in plan("lint")
    os.utime(tmp_path / "constraints.txt")                                    # a new pin, now
    assert "pip install" in plan("install") and "pip install" in plan("lint")
