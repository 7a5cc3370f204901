"""Long runs lose nothing (systems/common/long_runs.py): exact round trips through the journal,
resume after SIGKILL and Ctrl-C with the same table, identity checks, no worker left behind."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from systems.common.long_runs import (
    JournalMismatch,
    RunJournal,
    journal_part,
    open_journal,
    plain,
    process_pool,
    run_batches,
)
from systems.common.progress import Progress
from tests._processes import default_sigint

ROOT = Path(__file__).resolve().parents[1]


def _value(seed: int) -> dict:
    """A batch result with every type a journal holds, from the seed alone."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=3)
    return dict(seed=seed, mean=float(x.mean()), draws=x, ok=bool(x[0] > 0), pair=(seed, x[1]),
                worst=float("nan") if seed % 3 == 0 else -float("inf"), ints=np.arange(seed % 4, dtype=np.int32),
                rows=[dict(k=k, v=np.float64(x[k])) for k in range(3)], note=None)


def _same(a, b) -> bool:
    """Bitwise equality of journal values (NaN equal to NaN, arrays by dtype, shape and bits)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
                and a.shape == b.shape and a.tobytes() == b.tobytes())
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def test_values_read_back_bit_for_bit():
    v = _value(3)
    v["tiny"] = 5e-324
    v["neg_zero"] = -0.0
    v["third"] = 1.0 / 3.0
    v["f32"] = np.array([0.1, 2.5], dtype=np.float32)
    v["matrix"] = np.arange(6.0).reshape(2, 3) / 7.0
    back = plain(v)
    assert _same(back, v | {"rows": [dict(k=k, v=float(v["draws"][k])) for k in range(3)]})
    assert isinstance(back["pair"], tuple) and back["matrix"].shape == (2, 3)
    assert np.signbit(back["neg_zero"]) and back["tiny"] == 5e-324 and back["third"] == 1.0 / 3.0


@pytest.mark.parametrize("bad", [object(), {1: 2}, {"__tuple__": 1}, np.array(["a"]), {1.5}])
def test_values_that_are_not_plain_data_are_refused(bad):
    with pytest.raises(TypeError, match="journal"):
        plain(dict(x=bad))


def test_resumed_run_computes_only_the_missing_batches_and_returns_the_same(tmp_path):
    tasks = [((k, "cell"), k) for k in range(8)]
    calls = []

    def fn(seed):
        calls.append(seed)
        return _value(seed)

    reference = run_batches(fn, tasks)
    path = tmp_path / "j.jsonl"
    j = RunJournal(path, dict(trials=8, seed=0))
    run_batches(fn, tasks[:5], journal=j)
    calls.clear()
    bar = Progress(len(tasks), "test", stream=open(os.devnull, "w"))
    resumed = run_batches(fn, tasks, journal=RunJournal(path, dict(trials=8, seed=0), resume=True), progress=bar)
    assert calls == [5, 6, 7]
    assert bar.done == len(tasks)
    assert all(_same(a, b) for a, b in zip(resumed, reference))
    # a new run (resume=False) starts from nothing
    calls.clear()
    run_batches(fn, tasks, journal=RunJournal(path, dict(trials=8, seed=0)))
    assert calls == list(range(8))


def test_any_executor_gives_the_order_of_the_tasks(tmp_path):
    tasks = [(k, k) for k in range(12)]
    with ThreadPoolExecutor(3) as ex:
        got = run_batches(_value, tasks, executor=ex, journal=RunJournal(tmp_path / "j.jsonl", {}), max_pending=2)
    assert [g["seed"] for g in got] == list(range(12))
    assert all(_same(g, plain(_value(k))) for k, g in enumerate(got))


def test_resuming_another_run_names_what_differs(tmp_path):
    path = tmp_path / "j.jsonl"
    RunJournal(path, dict(trials=8, camera=dict(sigma=0.003)))
    with pytest.raises(JournalMismatch, match=r"identity.camera.sigma is 0.003 in the journal and 0.01"):
        RunJournal(path, dict(trials=8, camera=dict(sigma=0.01)), resume=True)
    path.write_text("not a journal\n")
    with pytest.raises(JournalMismatch, match="header"):
        RunJournal(path, {}, resume=True)
    with pytest.raises(ValueError, match="resume"):
        open_journal(None, {}, resume=True)
    assert open_journal(None, {}) is None


def test_a_line_cut_in_mid_write_is_dropped(tmp_path):
    path = tmp_path / "j.jsonl"
    j = RunJournal(path, {"seed": 1})
    for k in range(3):
        j.record(k, _value(k))
    with open(path, "ab") as f:
        f.write(b'{"key":3,"value":{"se')
    j2 = RunJournal(path, {"seed": 1}, resume=True)
    assert sorted(j2.completed) == [0, 1, 2]
    j2.record(3, _value(3))
    lines = path.read_text().splitlines()
    assert len(lines) == 5 and all(json.loads(line) for line in lines)


def test_a_runner_with_several_sweeps_keeps_one_journal_per_sweep(tmp_path):
    base = tmp_path / "dribble-cycle.journal.jsonl"
    a, b = journal_part(base, "fig11"), journal_part(base, "poincare")
    assert a == tmp_path / "dribble-cycle.journal.fig11.jsonl" and a != b and journal_part(None, "x") is None
    RunJournal(a, {"K": [50.0]}).record(0, 1.0)
    RunJournal(b, {"grid": 4}).record(0, 2.0)      # another identity beside it: both resume
    assert RunJournal(a, {"K": [50.0]}, resume=True).completed[0] == 1.0
    assert RunJournal(b, {"grid": 4}, resume=True).completed[0] == 2.0
    with pytest.raises(ValueError, match="part"):
        journal_part(base, "../x")


def test_repeated_keys_are_refused():
    with pytest.raises(ValueError, match="unique"):
        run_batches(_value, [(1, 1), (1, 2)])


# ---- interrupted processes -----------------------------------------------------------------------

SCRIPT = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, {root!r})
    import numpy as np
    from systems.common.long_runs import RunJournal, process_pool, run_batches

    def batch(seed):
        with open(os.path.join({folder!r}, f"pid_{{os.getpid()}}"), "w"):
            pass
        time.sleep(0.15)   # stands for seconds of simulation; the values depend on the seed only
        x = np.random.default_rng(seed).normal(size=4)
        return dict(seed=seed, x=x, s=float(x.sum()))

    if __name__ == "__main__":
        resume = sys.argv[1] == "resume"
        tasks = [(k, 1000 + k) for k in range(16)]
        j = RunJournal({journal!r}, dict(seed=0, trials=16), resume=resume)
        with process_pool(1) as ex:
            out = run_batches(batch, tasks, journal=j, executor=ex)
        print(sum(o["s"] for o in out).hex())
""")


def _script(tmp_path) -> Path:
    folder = tmp_path / "pids"
    folder.mkdir()
    path = tmp_path / "run.py"
    path.write_text(SCRIPT.format(root=str(ROOT), folder=str(folder), journal=str(tmp_path / "j.jsonl")))
    return path


def _wait_for_batches(journal: Path, n: int, proc, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if journal.exists() and len(journal.read_text().splitlines()) >= n + 1:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"the run did not finish {n} batches within {timeout} s")


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as f:
            return not any(line.startswith("State:") and "Z" in line.split()[1] for line in f)
    except FileNotFoundError:
        return False


def _run(script: Path, mode: str) -> str:
    r = subprocess.run([sys.executable, str(script), mode], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_half_way_then_resume_gives_the_uninterrupted_table_and_leaves_no_worker(tmp_path):
    script = _script(tmp_path)
    journal = tmp_path / "j.jsonl"
    proc = subprocess.Popen([sys.executable, str(script), "new"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=default_sigint)
    _wait_for_batches(journal, 6, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    workers = [int(p.name.split("_")[1]) for p in (tmp_path / "pids").iterdir()]
    assert workers and proc.pid not in workers
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 5.0:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "a worker outlived the killed run"
    done = len(journal.read_text().splitlines()) - 1
    assert 6 <= done < 16
    resumed = _run(script, "resume")
    assert len(journal.read_text().splitlines()) == 17
    assert resumed == _run(script, "new")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_leaves_a_valid_partial_journal(tmp_path):
    script = _script(tmp_path)
    journal = tmp_path / "j.jsonl"
    proc = subprocess.Popen([sys.executable, str(script), "new"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=default_sigint)
    _wait_for_batches(journal, 4, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode != 0 and b"KeyboardInterrupt" in err
    lines = journal.read_text().splitlines()
    assert 4 <= len(lines) - 1 < 16 and all(json.loads(line) for line in lines)
    assert _run(script, "resume") == _run(script, "new")


def test_process_pool_checks_its_size():
    with pytest.raises(ValueError, match="workers"):
        with process_pool(0):
            pass
