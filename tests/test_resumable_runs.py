"""Long runs lose nothing (issue 17, item 6) for the dribbling analyses: the Poincare grids and
the stiffness sweeps write each finished batch to a journal as they go, a resumed run gives the
table of an uninterrupted one, Ctrl-C leaves a valid partial journal; through the CLI too."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from systems.common.long_runs import JournalMismatch
from systems.dribbling.cycle import stability_region
from tests._processes import default_sigint

ROOT = Path(__file__).resolve().parents[1]
A3, T3 = np.linspace(0.12, 0.24, 3), np.linspace(0.40, 0.52, 3)


def _same_region(a, b):
    return (np.array_equal(a.exists, b.exists) and np.array_equal(a.spectral_radius, b.spectral_radius, equal_nan=True)
            and a.reason.tolist() == b.reason.tolist())


def test_poincare_grid_resumed_from_a_partial_journal_equals_the_uninterrupted_grid(tmp_path):
    ref = stability_region(200.0, 0.6, A3, T3, method="poincare")
    path = tmp_path / "grid.jsonl"
    full = stability_region(200.0, 0.6, A3, T3, method="poincare", journal=path)
    assert _same_region(full, ref)
    lines = path.read_text().splitlines()
    assert len(lines) == 1 + 9 and json.loads(lines[0])["identity"]["runner"] == "stability_region"
    path.write_text("\n".join(lines[:5]) + "\n" + lines[5][:20])      # 4 points kept, a line cut by a kill
    resumed = stability_region(200.0, 0.6, A3, T3, method="poincare", journal=path, resume=True)
    assert _same_region(resumed, ref) and len(path.read_text().splitlines()) == 10
    with pytest.raises(JournalMismatch, match="A_values"):       # another grid: refused, not mixed in
        stability_region(200.0, 0.6, A3 + 0.01, T3, method="poincare", journal=path, resume=True)


def _cli(out: Path, args, resume=False):
    cmd = [sys.executable, "-m", "diagrams", *args, "--out", str(out)] + (["--resume"] if resume else [])
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg", DRAKE_ALLOW_NETWORK="none")
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=default_sigint)


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def _interrupt_when(proc, journal: Path, n: int, sig, timeout: float = 300.0) -> None:
    """Send ``sig`` once ``journal`` holds ``n`` finished batches (header + n lines)."""
    t0 = time.monotonic()
    while _lines(journal) < n + 1:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, f"{journal.name} did not reach {n} batches"
        time.sleep(0.05)
    proc.send_signal(sig)
    proc.communicate(timeout=60)


def _valid_journal(path: Path) -> int:
    lines = path.read_text().splitlines()
    assert all(json.loads(line) for line in lines)      # every line complete JSON
    return len(lines) - 1


def _finish(out: Path, args) -> str:
    proc = _cli(out, args, resume=True)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr.decode()[-3000:]
    return stdout.decode()


@pytest.mark.slow
def test_dribble_cycle_killed_then_interrupted_then_resumed_gives_the_uninterrupted_map(tmp_path):
    """``dribble-cycle --poincare-grid 6`` (tiny grids elsewhere): SIGKILL during the Poincare
    map, a resumed run stopped by Ctrl-C, a second resume to the end: the route map and the
    Fig. 14 sweep equal those of an uninterrupted computation."""
    from diagrams.dribbling.figures import simulated_cycles, stability_map_comparison

    args = ["dribble-cycle", "--grid", "10", "--poincare-grid", "6", "--set", "fig11_stiffnesses=[200.0]",
            "--set", "table_stiffnesses=[200.0]"]
    out = tmp_path / "out"
    journal = out / "dribble-cycle.journal.poincare.jsonl"
    _interrupt_when(_cli(out, args), journal, 8, signal.SIGKILL)
    killed = _valid_journal(journal)
    assert 8 <= killed < 36
    proc = _cli(out, args, resume=True)
    _interrupt_when(proc, journal, killed + 6, signal.SIGINT)
    assert proc.returncode != 0
    partial = _valid_journal(journal)
    assert killed + 6 <= partial < 36 or partial == 36
    text = _finish(out, args)
    assert _valid_journal(journal) == 36 and "route comparison" in text
    ref_dir = tmp_path / "ref"
    ref = stability_map_comparison(ref_dir, n=6)
    with np.load(out / "stability_map_routes.npz") as got, np.load(ref_dir / "stability_map_routes.npz") as want:
        for k in ("paper", "exact", "poincare", "rho_poincare"):
            np.testing.assert_array_equal(got[k], want[k])
    assert f"'exists_poincare': {ref['exists_poincare']}" in text
    curve = simulated_cycles(np.geomspace(45, 650, 14))
    with np.load(out / "fig14_peak_power.npz") as got:
        np.testing.assert_array_equal(got["P_max"], [np.nan if o is None else o["P_max"] for o in curve.values()])


@pytest.mark.slow
def test_dribble_elastic_arm_compare_killed_then_interrupted_then_resumed_gives_the_uninterrupted_table(tmp_path):
    """``dribble-elastic-arm`` with the prediction table at three settings (0.3 s runs): SIGKILL
    after the first, Ctrl-C after the second, resume: the table equals an uninterrupted one."""
    from diagrams.dribbling.elastic_arm_study import format_table, prediction_table

    args = ["dribble-elastic-arm", "--duration", "0.05", "--set", "compare_sigmas=[0.0, 5.0, 10.0]",
            "--set", "compare_duration=0.3"]
    out = tmp_path / "out"
    journal = out / "dribble-elastic-arm.journal.jsonl"
    _interrupt_when(_cli(out, args), journal, 1, signal.SIGKILL)
    assert _valid_journal(journal) in (1, 2)
    proc = _cli(out, args, resume=True)
    _interrupt_when(proc, journal, 2, signal.SIGINT)
    assert proc.returncode != 0 and _valid_journal(journal) in (2, 3)
    _finish(out, args)
    assert _valid_journal(journal) == 3
    ref = format_table(prediction_table((0.0, 5.0, 10.0), duration=0.3))
    assert (out / "elastic_arm_prediction.md").read_text() == ref + "\n"
    with np.load(out / "elastic_arm_prediction.npz") as d:
        assert d["failure"].tolist() == ["", "", ""] and int(d["count_ok"]) == 3
