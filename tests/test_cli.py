"""CLI: subcommands exist, take --out, write PNG and NPZ there; figure helpers; HTML replay."""
import subprocess
import sys

import numpy as np
import pytest

from diagrams.cli import main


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
    try:
        path = dribbling_1dof_replay(res, tmp_path / "replay.html", fps=30)
    except RuntimeError as err:  # Meshcat could not open its local server here
        pytest.skip(f"Meshcat unavailable: {err}")
    html = path.read_text()
    assert "<html" in html.lower() and "animation" in html


def test_esp_gains_cli(tmp_path):
    assert main(["esp-gains", "--out", str(tmp_path)]) == 0
    d = np.load(tmp_path / "fig05_06_gains.npz")
    assert d["k_esp"].shape == d["k_fl"].shape and (tmp_path / "fig06_gain_cuts.png").exists()
    out = subprocess.run([sys.executable, "-m", "diagrams", "--help"], capture_output=True, text=True, check=True)
    for cmd in ("esp-gains", "esp-impact", "esp-tracking"):
        assert cmd in out.stdout


def test_throw_and_catch_cli_writes_outputs(tmp_path):
    assert main(["throw-and-catch", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig17_throw_and_catch.png").stat().st_size > 10_000
    d = np.load(tmp_path / "throw_and_catch.npz")
    assert d["ball_uw"].shape[0] == 2 and d["t"].size == d["ball_uw"].shape[1]


def test_dribble_arm_cli_planar_and_observer(tmp_path):
    assert main(["dribble-arm", "--out", str(tmp_path), "--case", "planar", "--duration", "1.0"]) == 0
    assert (tmp_path / "fig32_planar.png").stat().st_size > 10_000
    d = np.load(tmp_path / "fig32_planar.npz")
    assert d["t"][-1] == pytest.approx(1.0, abs=2e-3) and d["ball_position"].shape[1] == 3
    assert main(["dribble-arm", "--out", str(tmp_path), "--case", "observer"]) == 0
    assert (tmp_path / "fig22_23_observer_study.png").stat().st_size > 10_000


def test_dribble_elastic_arm_cli(tmp_path):
    assert main(["dribble-elastic-arm", "--out", str(tmp_path), "--duration", "1.0", "--set", "compare=false"]) == 0
    for name in ("elastic_arm_dribbling.png", "elastic_arm_dribbling.npz"):
        assert (tmp_path / name).is_file()
    data = np.load(tmp_path / "elastic_arm_dribbling.npz")
    assert {"K_eff", "sigma_deg", "joint_torque", "motor_power", "scenario"} <= set(data.files)
    with pytest.raises(SystemExit):
        main(["dribble-elastic-arm", "--out", str(tmp_path), "--sigma", "12"])


def test_elastic_arm_replay(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")
    try:
        assert main(["dribble-elastic-arm", "--out", str(tmp_path), "--duration", "0.3", "--set", "compare=false",
                     "--html"]) == 0
    except RuntimeError as err:  # Meshcat could not open its local server here
        pytest.skip(f"Meshcat unavailable: {err}")
    html = (tmp_path / "elastic_arm_replay.html").read_text()
    assert "<html" in html.lower() and "animation" in html
