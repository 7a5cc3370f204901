"""CLI: subcommands exist, take --out, write PNG and NPZ there; figure helpers; HTML replay;
bad arguments found by hand on a fresh clone end with one line and exit status 2."""
import re
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from diagrams import cli
from diagrams.cli import main

#: The one way Drake's Meshcat fails when its localhost server cannot start (the constructor's
#: RuntimeError); any other error of a replay is a failure of the test.
MESHCAT_NO_PORT = "Meshcat failed to open a websocket port"


def _meshcat_or_skip():
    """Skip only if Meshcat itself cannot open its local server here."""
    from pydrake.geometry import Meshcat

    try:
        Meshcat()
    except RuntimeError as err:
        if str(err).startswith(MESHCAT_NO_PORT):
            pytest.skip(f"Meshcat unavailable: {err}")
        raise


def test_help_lists_subcommands():
    out = subprocess.run([sys.executable, "-m", "diagrams", "--help"], capture_output=True, text=True, check=True)
    for cmd in ("dribble-1dof", "dribble-cycle", "demo"):
        assert cmd in out.stdout


def test_dribble_1dof_writes_outputs(tmp_path):
    assert main(["dribble-1dof", "--out", str(tmp_path), "--duration", "1.0"]) == 0
    assert (tmp_path / "fig20_dribbling_1dof.png").stat().st_size > 10_000
    d = np.load(tmp_path / "fig20_dribbling_1dof.npz")
    assert d["t"][-1] == pytest.approx(1.0)


def test_bad_cli_arguments(tmp_path):
    with pytest.raises(SystemExit):
        main(["dribble-1dof", "--out", str(tmp_path), "--duration", "-1"])
    with pytest.raises(SystemExit):
        main(["dribble-cycle", "--out", str(tmp_path), "--grid", "3"])


def test_fig19_eps_delta(tmp_path):
    from diagrams.dribbling.figures import fig19

    r = fig19(tmp_path)
    assert r["max_forward_norm"] == pytest.approx(r["eps"], rel=1e-3)  # B_I touches the border of B_III
    assert 0 < r["delta"] < r["eps"]
    assert (tmp_path / "fig19_eps_delta.png").exists()


def test_fig17_same_energy(tmp_path):
    from diagrams.dribbling.figures import fig17

    r = fig17(tmp_path)
    c_soft, c_stiff = r["cycles"]
    b = c_soft.ball
    for c in (c_soft, c_stiff):
        E = b.m_B * b.g * c.z_BI[0] + 0.5 * b.m_B * c.z_BI[1] ** 2
        assert E == pytest.approx(r["E_target"], rel=1e-6)
    assert c_stiff.T < c_soft.T  # the stiffer hand needs a faster trajectory (Fig. 17)


def test_html_replay(tmp_path, monkeypatch):
    """Meshcat needs its localhost server; only that is allowed (no package downloads)."""
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")
    from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
    from diagrams.dribbling.replay import dribbling_1dof_replay

    res = simulate_dribbling_1dof(**dict(Dribble1DofScenario().simulate_kwargs(), duration=0.5))
    _meshcat_or_skip()
    path = dribbling_1dof_replay(res, tmp_path / "replay.html", fps=30)
    html = path.read_text()
    assert "<html" in html.lower() and "animation" in html


def test_help_lists_the_esp_commands():
    out = subprocess.run([sys.executable, "-m", "diagrams", "--help"], capture_output=True, text=True, check=True)
    for cmd in ("esp-gains", "esp-impact", "esp-tracking"):
        assert cmd in out.stdout


def test_dribble_elastic_arm_refuses_a_sigma_out_of_range(tmp_path):
    with pytest.raises(SystemExit):
        main(["dribble-elastic-arm", "--out", str(tmp_path), "--sigma", "12"])


def test_elastic_arm_replay(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")
    _meshcat_or_skip()
    assert main(["dribble-elastic-arm", "--out", str(tmp_path), "--duration", "0.3", "--set", "compare=false",
                 "--html"]) == 0
    html = (tmp_path / "elastic_arm_replay.html").read_text()
    assert "<html" in html.lower() and "animation" in html


# ---- bad input found by hand on a fresh clone (issue 17 item 8) ------------------------------

def _fails_with_one_line(argv, capsys) -> str:
    with pytest.raises(SystemExit) as ex:
        main(argv)
    err = capsys.readouterr().err
    assert ex.value.code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("text, needles", [
    ("ball: {K_H: [1, 2\n", ["not valid YAML", "line 2"]),      # an unclosed [ (was a 64-line traceback)
    ("", ["is empty"]),                                        # was "expected str ... not NoneType"
    ("# nothing but a comment\n", ["is empty"]),
    ("duration: abc\n", ["duration: expected a number, got 'abc'"]),
    ("ball:\n  K_X: 300\n", ["ball.K_X", "BallParams", "did you mean K_H"]),   # names the parent
    ("hand: {z_startt: 0.6}\n", ["hand.z_startt", "did you mean z_start"]),
    ("duration: 1.0\nduration: 2.0\n", ["duplicate key 'duration'"]),
    ("- 1\n- 2\n", ["holds a list, not a mapping"]),
])
def test_bad_scenario_file_one_line(text, needles, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    err = _fails_with_one_line(["dribble-1dof", "--scenario", str(path), "--out", str(out)], capsys)
    assert str(path) in err and all(n in err for n in needles), err
    assert not out.exists()


@pytest.mark.parametrize("item, needle", [
    ("ball_initial_state=1", "ball_initial_state: expected a list, got 1"),
    ("duration=abc", "duration: expected a number"),
    ("duration=[", "not valid YAML"),
    ("ball.k_h=300", "did you mean ball.K_H"),
    ("bal.K_H=300", "did you mean ball"),
    ("ball={K_X: 3}", "ball.K_X"),
    ("contact=1", "unknown path contact"),
])
def test_bad_set_one_line(item, needle, tmp_path, capsys):
    err = _fails_with_one_line(["dribble-1dof", "--set", item, "--out", str(tmp_path / "out")], capsys)
    assert needle in err, err


def test_scenario_directory_is_named_as_such(tmp_path, capsys):
    err = _fails_with_one_line(["dribble-1dof", "--scenario", str(tmp_path), "--out", str(tmp_path / "o")], capsys)
    assert "is a directory" in err and "no such file" not in err


def test_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    err = _fails_with_one_line(["dribble-1dof", "--duration", "0.1", "--out", ""], capsys)
    assert "--out" in err and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("address", ["notanaddress", "tcp://host", "host:0", "host:70000", "http://h:1", "a b:1"])
def test_scheduler_that_is_no_address_fails_before_out_is_created(address, tmp_path, capsys):
    out = tmp_path / "out"
    err = _fails_with_one_line(["catch-monte-carlo", "--trials", "1", "--scheduler", address, "--out", str(out)],
                               capsys)
    assert "--scheduler" in err and "tcp://HOST:PORT" in err and not out.exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_scheduler_where_nothing_listens_fails_at_once(tmp_path, capsys):
    out = tmp_path / "out"
    t0 = time.monotonic()
    err = _fails_with_one_line(["catch-monte-carlo", "--trials", "1", "--scheduler", f"127.0.0.1:{_free_port()}",
                                "--out", str(out)], capsys)
    assert "no dask scheduler answers" in err and not out.exists()
    assert time.monotonic() - t0 < cli.SCHEDULER_TIMEOUT_S


def test_scheduler_that_never_answers_fails_within_the_timeout(tmp_path, capsys, monkeypatch):
    """A listener that accepts the connection and says nothing (dask's own client waits forever)."""
    monkeypatch.setattr(cli, "SCHEDULER_TIMEOUT_S", 1.0)
    out = tmp_path / "out"
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        t0 = time.monotonic()
        err = _fails_with_one_line(["catch-monte-carlo", "--trials", "1", "--scheduler",
                                    f"tcp://127.0.0.1:{silent.getsockname()[1]}", "--out", str(out)], capsys)
        elapsed = time.monotonic() - t0
    assert "did not complete dask's handshake within 1 s" in err and not out.exists()
    assert elapsed < 10.0


# ---- what a new user tripped over ------------------------------------------------------------

@pytest.mark.parametrize("argv", [[]] + [[c.name] for c in cli.COMMANDS] + [["scenario"]],
                         ids=lambda a: a[0] if a else "main")
def test_help_names_no_issue_numbers(argv, capsys):
    with pytest.raises(SystemExit):
        main(argv + ["--help"])
    out = capsys.readouterr().out
    assert "--help" in out or "COMMAND" in out
    assert not re.search(r"\bissues? ?#?\d+", out, re.I), re.search(r".*\bissues? ?#?\d+.*", out, re.I).group(0)


def test_catch_plan_prints_readable_text(tmp_path, capsys):
    assert main(["catch-plan", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "solved by SNOPT" in out or "solved by IPOPT" in out
    assert "SolutionResult" not in out and "{" not in out and "'" not in out
    assert re.search(r"standard kinematics \(q3 = 0\): speed lower: [0-9.]+ rad/s beyond the limit", out), out


def test_planner_status_and_excess_as_words():
    from systems.catching.planner import excess_text, status_text

    assert status_text("SolutionResult.kSolutionFound") == "solution found"
    assert status_text("SolutionResult.kInfeasibleConstraints") == "infeasible constraints"
    assert excess_text({"power": -1.0, "torque upper": 3.25, "reach": 0.01}) == (
        "torque upper: 3.25 N m beyond the limit; reach: 0.01 m^2 beyond the limit")
    assert excess_text({"power": -1.0}) == "no limit exceeded"


def test_no_compare_skips_the_prediction_table(tmp_path, capsys):
    assert main(["dribble-elastic-arm", "--out", str(tmp_path), "--duration", "0.2", "--no-compare"]) == 0
    assert not (tmp_path / "elastic_arm_prediction.md").exists()
    s = cli._load(next(c for c in cli.COMMANDS if c.name == "dribble-elastic-arm"),
                  cli._parser().parse_args(["dribble-elastic-arm", "--out", "x", "--no-compare"]))
    assert s.compare is False


def test_the_prediction_table_reports_progress(tmp_path, capsys):
    assert main(["dribble-elastic-arm", "--out", str(tmp_path), "--duration", "0.2", "--set", "compare_sigmas=[0.0, 5.0]",
                 "--set", "compare_duration=0.2"]) == 0
    captured = capsys.readouterr()
    assert "prediction table: 2 stiffness settings" in captured.out and "--no-compare" in captured.out
    assert "prediction table, stiffness settings: 1/2 (50 %)" in captured.err
    assert "prediction table, stiffness settings: 2/2 (100 %)" in captured.err


def test_html_where_meshcat_may_not_start_fails_before_anything_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "none")
    out = tmp_path / "o"
    err = _fails_with_one_line(["dribble-1dof", "--duration", "0.1", "--html", "--out", str(out)], capsys)
    assert "--html" in err and "DRAKE_ALLOW_NETWORK='none'" in err and not out.exists()
