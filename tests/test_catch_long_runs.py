"""Long catching runs lose nothing, end to end through the CLI (issue 17 item 6): a
``catch-monte-carlo`` run killed half-way (SIGKILL) or interrupted (Ctrl-C) and resumed with
``--resume`` writes the same table (md and npz) as an uninterrupted run with the same seed, the
journal stays valid, and killing the CLI leaves no worker process, with the default process pool
and with a dask LocalCluster (``--scheduler local``)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests._processes import default_sigint

ROOT = Path(__file__).resolve().parents[1]
#: The fast relative route in one-trial batches: 6 sets x 40 trials = 240 journal lines.
ARGS = ["catch-monte-carlo", "--route", "relative", "--trials", "40", "--seed", "3", "--workers", "1",
        "--set", "batch_size=1"]
BATCHES = 6 * 40

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _env():
    return dict(os.environ, PYTHONPATH=str(ROOT), DRAKE_ALLOW_NETWORK="none", MPLBACKEND="Agg")


def _cli(out: Path, *extra, wait=True):
    cmd = [sys.executable, "-m", "diagrams", *ARGS, "--out", str(out), *extra]
    if not wait:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env(), cwd=ROOT,
                                preexec_fn=default_sigint)
    r = subprocess.run(cmd, capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return r


def _journal(out: Path) -> Path:
    return out / "catch-monte-carlo.journal.jsonl"


def _wait_for_lines(path: Path, n: int, proc, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and len(path.read_text().splitlines()) >= n + 1:
            return
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        time.sleep(0.02)
    raise AssertionError(f"no {n} batches in {path} within {timeout} s")


def _descendants(pid: int) -> list:
    children = {}
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                with open(f"/proc/{p}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(p))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _tables(out: Path):
    md = (out / "table_III_relative.md").read_text()
    with np.load(out / "table_III_relative.npz") as d:
        arrays = {k: d[k] for k in d.files}
    return md, arrays


def _same_tables(a, b) -> None:
    assert a[0] == b[0]
    assert a[1].keys() == b[1].keys()
    for k in a[1]:
        assert a[1][k].dtype == b[1][k].dtype and np.array_equal(a[1][k], b[1][k]), k


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("uninterrupted")
    _cli(out)
    lines = _journal(out).read_text().splitlines()
    assert len(lines) == BATCHES + 1
    return _tables(out)


@pytest.mark.slow
def test_sigkill_half_way_then_resume_gives_the_same_table_and_leaves_no_worker(tmp_path, reference):
    proc = _cli(tmp_path, wait=False)
    _wait_for_lines(_journal(tmp_path), 30, proc)
    workers = _descendants(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert workers, "the run had no worker process"
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 10.0:
        time.sleep(0.05)
    assert not [w for w in workers if _alive(w)], "a worker outlived the killed CLI"
    done = len(_journal(tmp_path).read_text().splitlines()) - 1
    assert 30 <= done < BATCHES
    assert not (tmp_path / "table_III_relative.md").exists()
    _cli(tmp_path, "--resume")
    assert len(_journal(tmp_path).read_text().splitlines()) == BATCHES + 1
    _same_tables(_tables(tmp_path), reference)


@pytest.mark.slow
def test_ctrl_c_leaves_a_valid_partial_journal_and_resume_completes_it(tmp_path, reference):
    proc = _cli(tmp_path, wait=False)
    _wait_for_lines(_journal(tmp_path), 20, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and b"KeyboardInterrupt" in err
    lines = _journal(tmp_path).read_text().splitlines()
    assert 20 <= len(lines) - 1 < BATCHES and all(json.loads(line) for line in lines)
    assert json.loads(lines[0])["identity"]["seed"] == 3
    _cli(tmp_path, "--resume")
    _same_tables(_tables(tmp_path), reference)
    # a resume with other arguments is refused, naming what differs, and leaves the journal alone
    other = [a if a != "3" else "4" for a in ARGS]      # --seed 4
    r = subprocess.run([sys.executable, "-m", "diagrams", *other, "--out", str(tmp_path), "--resume"],
                       capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
    assert r.returncode != 0 and "identity.seed is 3 in the journal and 4" in r.stderr
    assert len(_journal(tmp_path).read_text().splitlines()) == BATCHES + 1


@pytest.mark.slow
def test_sigkill_leaves_no_dask_worker(tmp_path):
    """``--scheduler local``: the LocalCluster's worker (a spawned ``dask worker`` process) and the
    multiprocessing resource tracker watch their parent and exit when the CLI is killed."""
    pytest.importorskip("dask.distributed")
    proc = _cli(tmp_path, "--scheduler", "local", wait=False)
    _wait_for_lines(_journal(tmp_path), 5, proc, timeout=180.0)
    workers = _descendants(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert workers
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 20.0:
        time.sleep(0.1)
    assert not [w for w in workers if _alive(w)], "a dask worker outlived the killed CLI"
