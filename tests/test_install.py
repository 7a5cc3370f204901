"""``pip install .`` (not editable) gives a working package: the models are package data.

The project is installed with ``pip install --no-deps --target TMP .``; a subprocess started in
an empty folder, with only TMP in front of the test venv's own packages (drake, numpy), loads
every URDF through the installed ``systems.common.models``, builds an arm, and reads a shipped
scenario file.
"""
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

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
                            str(src)], capture_output=True, text=True)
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
