"""Every shipped scenario file runs (Drake's hardware_sim smoke-test pattern): each
``diagrams/scenarios/*.yaml`` is loaded by its command, shortened with ``--set`` overrides (short
durations, one trial, the coarsest grid) and run through the CLI into a temporary folder; every
``.npz`` it writes must hold the scenario it ran. The files are found in the package, so a new
file is covered without editing this test; a new command needs its shortening in ``SHORT``.

Measured (``pytest --durations``): see ``SLOW``; the commands whose short form still takes about
10 s or more (every part of the demo, the online table's four trials, the cycle analysis's fixed
figures, the observer study) are marked slow: about 100 s for all files together, one process.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from diagrams.cli import COMMANDS, main, scenario_text
from diagrams.scenarios import ScenarioError, load_scenario, scenario_files
from systems.common.failures import ARM_CATCHING

#: ``--set`` overrides that make each command's scenario short. Keyed by command name.
SHORT = {
    "dribble-1dof": ["duration=0.2"],
    "dribble-cycle": ["grid=10", "fig11_stiffnesses=[200.0]", "table_stiffnesses=[200.0]"],
    "esp-gains": ["n=5"],
    "esp-impact": ["duration=0.3", "stiffnesses=[medium]", "controllers=[esp+]"],
    "esp-tracking": ["controllers=[esp]"],
    "catch-theory": [],
    "catch-plan": [],
    "throw-and-catch": [],
    "catch-monte-carlo": ["trials=1", "sets=[a]", "workers=1"],
    "catch-online-table": ["trials=1", "sigmas=[0.003]", "workers=1"],
    # a throw 30 deg off in azimuth: "unreachable" at the first estimate (the planner is not run)
    "catch-arm": ["throw.d_azimuth_deg=30.0"],
    # a blind rig (99.9 % of the image pairs lost): no estimate, no re-plan, the nominal plan only;
    # no offline cells
    "catch-arm-table": ["trials=1", "sigmas=[0.003]", "spreads=[paper_u1]", "offline=false", "workers=1",
                        "cameras.dropout=0.999"],
    "dribble-elastic-arm": ["duration=0.2", "compare_sigmas=[0.0]", "compare_duration=0.2"],
    "dribble-arm": ["duration=0.2", "tracking_time=0.0", "tracking_duration=2.01"],
    "fault-campaign": ["loops=[one_dof]", "faults=[dropout, ball_mass]", "duration=1.0", "workers=1"],
    "demo": ["dribble_1dof.duration=0.2", "dribble_cycle.grid=10", "dribble_cycle.fig11_stiffnesses=[200.0]",
             "dribble_cycle.table_stiffnesses=[200.0]", "esp_gains.n=5", "esp_impact.duration=0.3",
             "esp_impact.controllers=[esp+]", "dribble_arm.duration=0.2"],
}
#: The commands whose short form still takes about 10 s or more (measured on the 2-core machine,
#: lightly loaded: demo 30 s (every part), catch-online-table 21 s (its four trials), catch-arm-table
#: 19 s at a load of 11 (one trial caught on the nominal plan), dribble-cycle
#: 12 s, dribble-arm 10 s (the observer study's four runs); catch-theory 6.6 s, throw-and-catch
#: 6.1 s, esp-tracking 5.9 s, dribble-elastic-arm 5.3 s, esp-gains 3.8 s, the others about 1 s;
#: under a load of 6 about 2.5x as long).
SLOW = {"demo", "catch-online-table", "catch-arm-table", "dribble-cycle", "dribble-arm"}

# What a command's run must have written, beyond the ``scenario`` entry of every ``.npz``
# (these replace the CLI tests that ran the same commands).

def _check_esp_gains(out):
    d = np.load(out / "fig05_06_gains.npz")
    assert d["k_esp"].shape == d["k_fl"].shape == (5, 5, 4) and (out / "fig06_gain_cuts.png").is_file()


def _check_throw_and_catch(out):
    assert (out / "fig17_throw_and_catch.png").stat().st_size > 10_000
    d = np.load(out / "throw_and_catch.npz")
    assert d["ball_uw"].shape[0] == 2 and d["t"].size == d["ball_uw"].shape[1]


def _check_dribble_arm(out):
    for name in ("fig32_planar.png", "fig22_23_observer_study.png", "fig33_34_arm.png", "fig35_tracking.png"):
        assert (out / name).stat().st_size > 10_000, name
    d = np.load(out / "fig32_planar.npz")
    assert d["t"][-1] == pytest.approx(0.2, abs=2e-3) and d["ball_position"].shape[1] == 3


def _check_dribble_elastic_arm(out):
    for name in ("elastic_arm_dribbling.png", "elastic_arm_prediction.png", "elastic_arm_prediction.md"):
        assert (out / name).is_file(), name
    data = np.load(out / "elastic_arm_dribbling.npz")
    assert {"K_eff", "sigma_deg", "joint_torque", "motor_power", "scenario"} <= set(data.files)


def _check_fault_campaign(out):
    d = np.load(out / "fault_campaign.npz")
    assert list(d["fault"]) == ["dropout", "ball_mass", "ball_mass"] and set(d["loop"]) == {"one_dof"}
    assert (out / "fault_campaign_survival.png").stat().st_size > 10_000
    assert "| one_dof |" in (out / "fault_campaign.md").read_text()


def _check_catch_arm(out):
    for name in ("arm_catch.png", "arm_catch_estimate.png"):
        assert (out / name).stat().st_size > 10_000, name
    d = np.load(out / "arm_catch.npz")
    assert str(d["failure"]) == "unreachable" and not d["success"]
    assert d["ball_position"].shape == (d["t"].size, 3) and d["q"].shape == (d["t"].size, 7)
    assert d["estimate_error"].shape == (d["estimate_time"].size, 3) and d["estimate_time"].size > 50


def _check_catch_arm_table(out):
    md = (out / "arm_table.md").read_text()
    assert "| paper U1" in md and "not run" in md
    d = np.load(out / "arm_table.npz")
    assert d["row0_online_failure"].shape == (1,) and "row0_offline_success" not in d.files
    assert set(d["row0_online_failure"]) <= {"", *ARM_CATCHING} and d["row0_online_solve_times"].size == 0
    assert (out / "arm_table.png").stat().st_size > 10_000


CHECKS = {"catch-arm": _check_catch_arm, "catch-arm-table": _check_catch_arm_table, "fault-campaign": _check_fault_campaign, "esp-gains": _check_esp_gains, "throw-and-catch": _check_throw_and_catch, "dribble-arm": _check_dribble_arm,
          "dribble-elastic-arm": _check_dribble_elastic_arm}

_BY_NAME = {c.name: c for c in COMMANDS}
FILES = scenario_files()


def test_every_shipped_file_is_a_command_with_a_short_form():
    assert set(FILES) <= set(_BY_NAME), f"files without a command: {sorted(set(FILES) - set(_BY_NAME))}"
    assert set(_BY_NAME) <= set(FILES), f"commands without a shipped file: {sorted(set(_BY_NAME) - set(FILES))}"
    assert set(SHORT) == set(_BY_NAME), f"add the short form of {sorted(set(_BY_NAME) - set(SHORT))} to SHORT"


@pytest.mark.parametrize("name", sorted(FILES))
def test_shipped_file_is_the_commented_defaults(name):
    """Each file is exactly what ``python -m diagrams scenario NAME`` prints (regenerate it with
    that command after changing a default or a field's documentation)."""
    cmd = _BY_NAME[name]
    assert FILES[name].read_text() == scenario_text(cmd), (
        f"regenerate: python -m diagrams scenario {name} > diagrams/scenarios/{name}.yaml")


def _params(names):
    return [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in sorted(names)]


@pytest.mark.parametrize("name", _params(FILES))
def test_shipped_scenario_file_runs_short(name, tmp_path, capsys):
    cmd = _BY_NAME[name]
    path = FILES[name]
    sets = SHORT[name]
    ran = load_scenario(cmd.scenario, path, sets)
    assert ran != cmd.scenario() or not sets, "the short form must change the scenario"
    out = tmp_path / "out"
    argv = [name, "--out", str(out), "--scenario", str(path)] + [a for s in sets for a in ("--set", s)]
    assert main(argv) == 0
    written = [p for p in out.rglob("*") if p.is_file()]
    assert any(p.suffix in (".png", ".md") for p in written), sorted(p.name for p in written)
    parts = [getattr(ran, f.name) for f in dataclasses.fields(ran)] if name == "demo" else [ran]
    for npz in (p for p in written if p.suffix == ".npz"):
        (tmp_path / "ran.yaml").write_text(str(np.load(npz, allow_pickle=True)["scenario"]))
        assert any(_loads_as(part, tmp_path / "ran.yaml") for part in parts), npz
    if name in CHECKS:
        CHECKS[name](out)
    assert "Traceback" not in capsys.readouterr().err


def _loads_as(scenario, path) -> bool:
    """The file at ``path`` is ``scenario`` (the demo's parts: one of them)."""
    try:
        return load_scenario(type(scenario), path) == scenario
    except ScenarioError:
        return False


def test_short_forms_are_valid_paths():
    """Every override of ``SHORT`` names a field (a typo would fail only in the slow runs)."""
    for name, sets in SHORT.items():
        s = load_scenario(_BY_NAME[name].scenario, overrides=sets)
        assert dataclasses.is_dataclass(s)
