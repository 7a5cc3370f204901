"""Scenarios as data: YAML round trips through Drake's yaml_load_typed / yaml_dump_typed, the
shipped files equal the defaults, --set overrides reach the physics, bad input fails cleanly."""
import subprocess
import sys

import numpy as np
import pytest

from diagrams.cli import COMMANDS, main
from diagrams.dribbling.one_dof import Dribble1DofScenario
from diagrams.scenarios import ScenarioError, dump_scenario, load_scenario, scenario_files


@pytest.mark.parametrize("cmd", COMMANDS, ids=[c.name for c in COMMANDS])
def test_shipped_file_equals_the_defaults_and_round_trips(cmd, tmp_path):
    files = scenario_files()
    assert load_scenario(cmd.scenario, files[cmd.name]) == cmd.scenario()
    path = tmp_path / "s.yaml"
    path.write_text(dump_scenario(cmd.scenario()))
    assert load_scenario(cmd.scenario, path) == cmd.scenario()


def test_overrides_reach_the_model_and_survive_a_round_trip(tmp_path):
    s = load_scenario(Dribble1DofScenario, overrides=["ball.K_H=300", "hand.A=0.15", "observer.tau_eq=0.02",
                                                     "ball_initial_state=[0.5, 3.0]"])
    assert (s.ball.K_H, s.hand.A, s.ball_initial_state) == (300.0, 0.15, (0.5, 3.0))
    kw = s.simulate_kwargs()
    assert kw["gains"].tau_eq == 0.02
    # the designed gains follow the stiffness: c^2 = K_H / m_B enters the finite-time condition
    assert kw["gains"].satisfies_condition(s.ball, 0.05, 3.0)
    assert kw["gains"] != Dribble1DofScenario().simulate_kwargs()["gains"]
    path = tmp_path / "s.yaml"
    path.write_text(dump_scenario(s))
    assert load_scenario(Dribble1DofScenario, path) == s


@pytest.mark.parametrize("override, message", [
    ("ball.K_X=3", "unknown path"),
    ("ball.K_H=-3", "BallParams.K_H = -3.0 is outside the valid range (0, inf)"),
    ("ball.K_H=abc", "ball.K_H: expected a number, got 'abc'"),
    ("duration", "must be PATH=VALUE"),
    ("duration=[1, 2]", "duration"),
    ("seed=1.5", "seed"),
])
def test_bad_overrides_name_the_problem(override, message):
    with pytest.raises(ScenarioError, match=None) as err:
        load_scenario(Dribble1DofScenario, overrides=[override])
    assert message in str(err.value)


def test_unknown_file_field_is_refused(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("ball: {K_H: 100, stiffness: 3}\n")
    with pytest.raises(ScenarioError, match="stiffness"):
        load_scenario(Dribble1DofScenario, path)


@pytest.mark.parametrize("argv, needle", [
    (["dribble-1dof", "--duration", "-1"], "--duration -1"),
    (["dribble-1dof", "--duration", "nan"], "finite"),
    (["dribble-1dof", "--noise", "-0.1"], "force_noise_std"),
    (["catch-monte-carlo", "--trials", "0"], "trials"),
    (["catch-monte-carlo", "--workers", "0"], "workers"),
    (["dribble-1dof", "--set", "ball.K_X=3"], "unknown path"),
    (["dribble-1dof", "--set", "hand.p=1.5"], "HandParams.p"),
    (["dribble-cycle", "--grid", "3"], "grid"),
])
def test_cli_bad_arguments_exit_2_with_one_line(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as ex:
        main(argv + ["--out", str(tmp_path / "o")])
    assert ex.value.code == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_out_that_cannot_be_created(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(SystemExit) as ex:
        main(["dribble-1dof", "--out", str(blocker / "sub"), "--duration", "0.1"])
    assert ex.value.code == 2 and "--out" in capsys.readouterr().err


def test_cli_writes_the_scenario_it_ran_into_every_npz(tmp_path):
    assert main(["dribble-1dof", "--out", str(tmp_path), "--duration", "0.3", "--set", "ball.K_H=300"]) == 0
    files = list(tmp_path.glob("*.npz"))
    assert files
    for f in files:
        text = str(np.load(f, allow_pickle=True)["scenario"])
        path = tmp_path / "ran.yaml"
        path.write_text(text)
        s = load_scenario(Dribble1DofScenario, path)
        assert s.ball.K_H == 300.0 and s.duration == 0.3


def test_help_shows_defaults_and_units():
    out = subprocess.run([sys.executable, "-m", "diagrams", "dribble-1dof", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "[s]" in out and "default 6.0" in out and "--set" in out
    out = subprocess.run([sys.executable, "-m", "diagrams", "scenario", "dribble-1dof", "--set", "ball.K_H=300"],
                         capture_output=True, text=True, check=True).stdout
    assert "K_H: 300.0" in out


@pytest.mark.parametrize("cmd", COMMANDS, ids=[c.name for c in COMMANDS])
def test_every_command_help_renders(cmd, capsys):
    with pytest.raises(SystemExit) as ex:
        main([cmd.name, "--help"])
    assert ex.value.code == 0
    out = capsys.readouterr().out
    assert "--out" in out and "--set" in out
