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


# ---- field documentation: one source for the YAML comments and the scenario reference ---------

def _scenario_classes():
    """Every dataclass reachable from a command's scenario (nested parameter classes too)."""
    import dataclasses
    import typing

    seen = []

    def walk(cls):
        if cls in seen:
            return
        seen.append(cls)
        for f in dataclasses.fields(cls):
            tp = typing.get_type_hints(cls)[f.name]
            for a in typing.get_args(tp) or (tp,):
                if dataclasses.is_dataclass(a):
                    walk(a)

    for c in COMMANDS:
        walk(c.scenario)
    return seen


@pytest.mark.parametrize("cls", _scenario_classes(), ids=lambda c: c.__name__)
def test_every_scenario_field_is_documented(cls):
    """The ``Attributes:`` section of each class names every field and nothing else."""
    import dataclasses

    from diagrams.scenarios import field_docs

    names = [f.name for f in dataclasses.fields(cls) if f.init]
    docs = field_docs(cls)
    assert [n for n in names if not docs.get(n)] == [], f"{cls.__qualname__}: fields without an Attributes entry"
    assert [k for k in docs if k not in names] == [], f"{cls.__qualname__}: entries that name no field"


def test_field_docs_reads_entries_continuations_and_groups():
    import dataclasses

    from diagrams.scenarios import field_docs

    @dataclasses.dataclass
    class Example:
        """Summary.

        Attributes:
            a: the first [m],
                continued.

                  x = 1   (an indented formula after a blank line)
            b, c: shared text [s].

        Notes:
            d: not a field entry.
        """

        a: float = 1.0
        b: float = 2.0
        c: float = 3.0

    assert field_docs(Example) == {"a": "the first [m], continued. x = 1   (an indented formula after a blank line)",
                                   "b": "shared text [s]. (b, c)", "c": "shared text [s]. (b, c)"}


def test_scenario_dump_has_a_comment_above_every_field_and_round_trips(tmp_path):
    import re

    from diagrams.dribbling.arm import DribbleArmScenario

    s = load_scenario(DribbleArmScenario, overrides=["ball.m_B=0.5", "simulator_config.accuracy=1e-5",
                                                     "contact.hand_friction.mu_s=1.0"])
    text = dump_scenario(s)
    lines = text.splitlines()
    keys = [i for i, line in enumerate(lines) if re.match(r"^\s*\w+:", line)]
    assert len(keys) > 100
    for i in keys:
        indent = len(lines[i]) - len(lines[i].lstrip())
        assert lines[i - 1].startswith(" " * indent + "# "), f"no comment above line {i + 1}: {lines[i]!r}"
    assert "  # ball mass [kg]" in text and "# largest integrator step [s], > 0." in text
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert load_scenario(DribbleArmScenario, path) == s
    plain = dump_scenario(s, comments=False)
    assert "#" not in plain and [ln for ln in lines if not ln.lstrip().startswith("#")] == plain.splitlines()


def test_scenario_command_prints_the_comments(capsys):
    assert main(["scenario", "dribble-1dof", "--set", "ball.K_H=300"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# Scenario of `python -m diagrams dribble-1dof` (Dribble1DofScenario)")
    assert "  # hand stiffness [N/m], > 0." in out and "K_H: 300.0" in out


# ---- SimulatorConfig in the scenarios ------------------------------------------------------------

def test_simulator_settings_are_drakes_simulator_config():
    """Same fields as pydrake's SimulatorConfig (start_time apart: a simulator starts at its
    context's time), applied by make_simulator as ExtractSimulatorConfig reads them back."""
    import dataclasses

    from pydrake.systems.analysis import ExtractSimulatorConfig, SimulatorConfig
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Integrator

    from systems.common.simulation import SimulatorSettings, make_simulator

    drake_fields = [f.name for f in SimulatorConfig.__fields__]
    assert [f.name for f in dataclasses.fields(SimulatorSettings)] == [n for n in drake_fields if n != "start_time"]
    b = DiagramBuilder()
    b.AddSystem(Integrator(1))
    diagram = b.Build()
    mine = SimulatorSettings(integration_scheme="runge_kutta5", max_step_size=0.003, accuracy=1e-7,
                             use_error_control=True, target_realtime_rate=2.0, publish_every_time_step=True)
    got = ExtractSimulatorConfig(make_simulator(diagram, mine))
    assert SimulatorSettings.from_drake(got) == mine
    assert SimulatorSettings.from_drake(ExtractSimulatorConfig(make_simulator(diagram, mine.drake()))) == mine
    assert make_simulator(diagram, mine, accuracy=1e-3).get_context().get_accuracy() == 1e-3
    with pytest.raises(ValueError, match="unknown settings"):
        make_simulator(diagram, integrator="runge_kutta5")


def test_scenario_simulator_config_reaches_the_simulator():
    """The scenario's simulator_config is the simulator's: a real-time rate of 1 makes 0.3 s
    take at least 0.3 s of wall time (as fast as possible: about 0.1 s)."""
    import time

    from systems.common.simulation import SimulatorSettings

    s = load_scenario(Dribble1DofScenario, overrides=["duration=0.3", "simulator_config.target_realtime_rate=1.0"])
    assert s.simulator_config == SimulatorSettings(accuracy=1e-6, max_step_size=1e-3, target_realtime_rate=1.0)
    t0 = time.perf_counter()
    paced = s.simulate()
    assert time.perf_counter() - t0 >= 0.3
    fast = load_scenario(Dribble1DofScenario, overrides=["duration=0.3"]).simulate()
    np.testing.assert_array_equal(paced.z_ball, fast.z_ball)
    # the accuracy acts on the integrated (hybrid) ball
    coarse = load_scenario(Dribble1DofScenario, overrides=["duration=0.3", "ball_model=hybrid",
                                                           "simulator_config.accuracy=1e-2"]).simulate()
    fine = load_scenario(Dribble1DofScenario, overrides=["duration=0.3", "ball_model=hybrid"]).simulate()
    assert not np.array_equal(coarse.z_ball, fine.z_ball)


@pytest.mark.parametrize("override, needle", [
    ("simulator_config.accuracy=0", "simulator_config.accuracy: SimulatorSettings.accuracy = 0.0 is outside"),
    ("simulator_config.integration_scheme=rk4", "simulator_config.integration_scheme: SimulatorSettings."
                                                "integration_scheme = 'rk4' is not one of"),
    ("simulator_config.start_time=1", "has no field 'start_time'"),
    ("simulator_config.target_realtime_rate=-1", "target_realtime_rate"),
])
def test_bad_simulator_config_names_the_dotted_path(override, needle):
    with pytest.raises(ScenarioError) as err:
        load_scenario(Dribble1DofScenario, overrides=[override])
    assert needle in str(err.value) and "\n" not in str(err.value)
