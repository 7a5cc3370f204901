"""Long runs that lose nothing: a journal of finished batches, a batch runner on any executor, and
a process pool whose workers die with the process that started them.

A Monte Carlo table, a Poincare grid or a stiffness sweep is a list of independent *batches*
(``(key, task)`` pairs). :func:`run_batches` computes the batches a :class:`RunJournal` does not
hold yet, on any ``concurrent.futures`` executor (dask.distributed's ``Client.get_executor()``
included), and appends each one to the journal the moment it finishes. A run that is interrupted
(Ctrl-C, SIGKILL, a lost machine) is continued by the same call with ``resume=True``: it reads
the journal, computes only the batches that are missing and returns the same values, in the same
order, as an uninterrupted run.

**The journal file** (JSON lines, one object per line, appended and fsync'ed batch by batch):
the first line is the header ``{"journal": 1, "identity": {...}}``; every further line is one
finished batch ``{"key": ..., "value": ...}``. Every line is complete JSON, so the file is valid
whenever the run stops; a last line cut off by SIGKILL in mid-write is dropped (and cut from the
file) when the journal is opened again. ``identity`` holds everything the batches depend on
(the runner's arguments and seed): resuming with another identity raises :class:`JournalMismatch`
naming the entries that differ, instead of mixing two runs in one table.

**Values** are JSON-like: dicts with string keys, lists, tuples, str, int, float (NaN and
infinities included), bool, None, numpy scalars and arrays. Floats are written with ``repr``, so
they read back bit for bit; tuples and arrays (dtype and shape) are tagged and come back as
tuples and arrays; numpy scalars come back as Python scalars. :func:`run_batches` returns every
value, the fresh ones included, as it reads back from the journal, so a resumed run and an
uninterrupted one return equal objects. Any other type is refused with a ``TypeError`` when the
batch is recorded: results go through the journal as plain data.

**Workers** of :func:`process_pool` ask the kernel for SIGKILL when their parent dies
(``prctl(PR_SET_PDEATHSIG)`` on Linux) and also watch their parent's pid, so killing the CLI
(even with SIGKILL) leaves no worker computing; an exception or Ctrl-C in the parent terminates
them at once instead of waiting for their running tasks.
"""
from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import json
import logging
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, wait
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from systems.common.validation import require_int

if TYPE_CHECKING:
    from systems.common.progress import Progress

_log = logging.getLogger(__name__)

#: Format version written in the header of every journal.
JOURNAL_VERSION = 1


class JournalMismatch(ValueError):
    """The journal on disk was written by a run with another identity (other arguments or seed)."""


# ---- encoding ------------------------------------------------------------------------------------

def _encode(value: Any, where: str = "value") -> Any:
    """``value`` as JSON-ready data; tuples and arrays tagged (see the module docstring)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        return _float(value) if isinstance(value, float) else int(value)
    if isinstance(value, np.generic):
        return _encode(value.item(), where)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise TypeError(f"{where}: a journal holds numeric arrays only, not dtype {value.dtype}")
        return {"__ndarray__": [_encode(x, where) for x in value.ravel().tolist()], "dtype": value.dtype.str,
                "shape": list(value.shape)}
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(x, f"{where}[{i}]") for i, x in enumerate(value)]}
    if isinstance(value, list):
        return [_encode(x, f"{where}[{i}]") for i, x in enumerate(value)]
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: a journal's dict keys must be str, not {type(k).__name__} ({k!r})")
            if k in _TAGS:
                raise TypeError(f"{where}: the dict key {k!r} is reserved for the journal's tags")
            out[k] = _encode(v, f"{where}[{k!r}]")
        return out
    raise TypeError(f"{where}: a journal holds dicts, lists, tuples, numbers, str, None and numpy arrays, "
                    f"not {type(value).__name__}")


_TAGS = ("__float__", "__tuple__", "__ndarray__")


def _float(x: float) -> float | dict:
    return x if math.isfinite(x) else {"__float__": repr(x)}


def _decode(data):
    if isinstance(data, list):
        return [_decode(x) for x in data]
    if isinstance(data, dict):
        if "__float__" in data:
            return float(data["__float__"])
        if "__tuple__" in data:
            return tuple(_decode(x) for x in data["__tuple__"])
        if "__ndarray__" in data:
            flat = [_decode(x) for x in data["__ndarray__"]]
            return np.array(flat, dtype=np.dtype(data["dtype"])).reshape(data["shape"])
        return {k: _decode(v) for k, v in data.items()}
    return data


def _dumps(data: object) -> str:
    return json.dumps(data, allow_nan=False, separators=(",", ":"))


def plain(value: object, where: str = "value") -> object:
    """``value`` as it reads back from a journal (the round trip every batch value makes)."""
    return _decode(json.loads(_dumps(_encode(value, where))))


def identity_of(obj: object) -> object:
    """A JSON-ready description of a run's arguments: dataclasses (parameter and scenario
    classes) as dicts of their fields, numpy values as lists, anything else by ``repr``."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"class": type(obj).__qualname__,
                **{f.name: identity_of(getattr(obj, f.name)) for f in dataclasses.fields(obj)}}
    if isinstance(obj, Mapping):
        return {str(k): identity_of(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [identity_of(x) for x in obj]
    if isinstance(obj, np.ndarray):
        return identity_of(obj.tolist())
    if isinstance(obj, np.generic):
        return identity_of(obj.item())
    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else repr(obj)
    return repr(obj)


# ---- the journal ---------------------------------------------------------------------------------

class RunJournal:
    """Finished batches of one run, kept in ``path`` (JSON lines, see the module docstring).

    ``RunJournal(path, identity, resume=False)`` starts a new journal (an existing file is
    replaced); with ``resume=True`` an existing journal of the same ``identity`` is continued (a
    missing file starts a new one) and one of another identity raises :class:`JournalMismatch`.
    """

    def __init__(self, path: str | os.PathLike[str], identity: object, *, resume: bool = False) -> None:
        self.path = Path(path)
        self.identity = plain(identity_of(identity), "identity")
        self._done: dict = {}
        if resume and self.path.exists():
            self._load()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_name(self.path.name + ".tmp")
            tmp.write_text(_dumps({"journal": JOURNAL_VERSION, "identity": _encode(self.identity)}) + "\n")
            os.replace(tmp, self.path)

    def _load(self) -> None:
        raw = self.path.read_bytes()
        end = raw.rfind(b"\n") + 1
        if end < len(raw):   # a line cut off in mid-write (SIGKILL): drop it and cut it from the file
            _log.warning("journal %s: dropping an incomplete last line (%d bytes)", self.path, len(raw) - end)
            with open(self.path, "r+b") as f:
                f.truncate(end)
        lines = raw[:end].decode().splitlines()
        if not lines:
            raise JournalMismatch(f"journal {self.path} has no header: it is not a journal of this library")
        try:
            header = json.loads(lines[0])
        except json.JSONDecodeError:
            raise JournalMismatch(f"journal {self.path}: the first line is not a journal header") from None
        if not isinstance(header, dict) or header.get("journal") != JOURNAL_VERSION:
            raise JournalMismatch(f"journal {self.path}: header {lines[0][:80]!r} is not a version-"
                                  f"{JOURNAL_VERSION} journal header")
        theirs = _decode(header.get("identity"))
        if theirs != self.identity:
            raise JournalMismatch(f"journal {self.path} belongs to another run: {_difference(theirs, self.identity)}; "
                                  "start it anew without resume, or give another output folder")
        for n, line in enumerate(lines[1:], start=2):
            entry = json.loads(line)
            self._done[_key(entry["key"])] = _decode(entry["value"])
        _log.info("journal %s: resuming with %d finished batches", self.path, len(self._done))

    @property
    def completed(self) -> Mapping:
        """The finished batches: {key: value} (read-only)."""
        return MappingProxyType(self._done)

    def __contains__(self, key: object) -> bool:
        return _key(key) in self._done

    def __len__(self) -> int:
        return len(self._done)

    def record(self, key: object, value: object) -> object:
        """Append one finished batch (flushed and fsync'ed); returns the value as it reads back."""
        key = _key(key)
        data = _encode(value)
        line = (_dumps({"key": _encode(key), "value": data}) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        try:
            os.write(fd, line)
            os.fsync(fd)
        finally:
            os.close(fd)
        self._done[key] = _decode(json.loads(_dumps(data)))
        return self._done[key]


def _key(key):
    """Batch keys: str, int or tuples of those (tuples survive the JSON round trip)."""
    if isinstance(key, list):
        key = tuple(key)
    if isinstance(key, dict) and "__tuple__" in key:
        key = _decode(key)
    if isinstance(key, tuple):
        return tuple(_key(k) for k in key)
    if isinstance(key, (bool, np.bool_)) or not isinstance(key, (str, int, np.integer)):
        raise TypeError(f"a batch key is a str, an int or a tuple of them, not {key!r}")
    return int(key) if isinstance(key, (int, np.integer)) else key


def _difference(a: Any, b: Any, path: str = "identity") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if a.get(k, "<missing>") != b.get(k, "<missing>"):
                return _difference(a.get(k, "<missing>"), b.get(k, "<missing>"), f"{path}.{k}")
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            if x != y:
                return _difference(x, y, f"{path}[{i}]")
    return f"{path} is {a!r} in the journal and {b!r} in this run"


# ---- running batches -----------------------------------------------------------------------------

def journal_part(path: str | os.PathLike[str] | None, part: str) -> Path | None:
    """The journal of one sweep ``part`` of a runner that makes several (each sweep has its own
    identity): ``<path without .jsonl>.<part>.jsonl`` beside ``path``; None when ``path`` is None."""
    if path is None:
        return None
    if not part or not all(c.isalnum() or c in "-_" for c in part):
        raise ValueError(f"part = {part!r} must be a non-empty name of letters, digits, '-' and '_'")
    path = Path(path)
    stem = path.name[:-len(".jsonl")] if path.name.endswith(".jsonl") else path.name
    return path.with_name(f"{stem}.{part}.jsonl")


def open_journal(path: str | os.PathLike[str] | None, identity: object, *,
                 resume: bool = False) -> RunJournal | None:
    """``RunJournal(path, identity, resume=resume)``, or None when ``path`` is None (no journal)."""
    if path is None:
        if resume:
            raise ValueError("resume = True needs a journal path (journal = None)")
        return None
    return RunJournal(path, identity, resume=resume)


def run_batches(fn: Callable[[Any], object], tasks: Iterable[tuple[object, Any]], *,
                journal: RunJournal | None = None, executor: Executor | None = None,
                progress: Progress | None = None, weight: Callable[[Any], float] | None = None,
                max_pending: int | None = None) -> list:
    """``[fn(task) for key, task in tasks]``, computed where ``journal`` holds no value for the
    key yet and recorded there as each batch finishes.

    ``tasks`` is a sequence of ``(key, task)`` with unique keys; ``fn`` and the tasks must be
    picklable when ``executor`` is a process or cluster executor (``submit`` is all it needs).
    Batches finish in any order; the returned list is in the order of ``tasks`` and holds every
    value as it reads back from a journal (:func:`plain`), so a resumed run returns what an
    uninterrupted one returns. ``progress`` (a ``systems.common.progress.Progress`` or None)
    advances by ``weight(task)`` (default 1) per batch, the journal's batches first. At most
    ``max_pending`` batches (default: all) are submitted at a time. On an exception (a failed
    batch, Ctrl-C) the batches not started are cancelled and the exception propagates; every
    batch finished before it is in the journal.
    """
    tasks = [(_key(k), t) for k, t in tasks]
    keys = [k for k, _ in tasks]
    if len(set(keys)) != len(keys):
        raise ValueError(f"run_batches: the batch keys are not unique ({len(keys) - len(set(keys))} repeated)")
    weight = (lambda task: 1) if weight is None else weight
    values = {}
    pending = []
    for k, t in tasks:
        if journal is not None and k in journal:
            values[k] = journal.completed[k]
            if progress is not None:
                progress.advance(weight(t))
        else:
            pending.append((k, t))

    def finish(k, t, value):
        values[k] = journal.record(k, value) if journal is not None else plain(value, f"batch {k!r}")
        if progress is not None:
            progress.advance(weight(t))

    if executor is None:
        for k, t in pending:
            finish(k, t, fn(t))
    elif pending:
        limit = len(pending) if max_pending is None else require_int("max_pending", max_pending, 1)
        queue = list(reversed(pending))
        running: dict = {}
        try:
            while queue or running:
                while queue and len(running) < limit:
                    k, t = queue.pop()
                    running[executor.submit(fn, t)] = (k, t)
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for f in done:
                    k, t = running.pop(f)
                    finish(k, t, f.result())
        except BaseException:
            for f in running:
                f.cancel()
            raise
    return [values[k] for k in keys]


# ---- workers that die with their parent ----------------------------------------------------------

_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int) -> None:
    """Worker initializer: SIGKILL this process when its parent dies (Linux prctl), and a watcher
    thread for the systems without it (and for a parent that died before the prctl)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch():
        while True:
            threading.Event().wait(0.5)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


@contextlib.contextmanager
def process_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A ``ProcessPoolExecutor`` of ``workers`` processes that die with this process (SIGKILL
    included) and are terminated at once when the ``with`` block ends by an exception (Ctrl-C);
    on a normal exit it waits for them as usual."""
    workers = require_int("workers", workers, 1)
    ex = ProcessPoolExecutor(workers, initializer=_die_with_parent, initargs=(os.getpid(),))
    try:
        yield ex
    except BaseException:
        procs = list((getattr(ex, "_processes", None) or {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.terminate()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(timeout=5.0)
        raise
    else:
        ex.shutdown(wait=True)
