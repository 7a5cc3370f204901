"""The record format of the benchmark figures, and its writer (shared by every benchmark script).

Each script collects its figures in a ``Recorder`` and writes them as one JSON file,
``DIR/<benchmark>.json`` (``--out DIR``, default ``out/benchmarks``)::

    {"schema": 1, "benchmark": "esp", "command": "benchmarks/esp.py", "settings": {...},
     "wall_time_s": 212.4, "figures": [FIGURE, ...]}

Every FIGURE is self-contained (records from several files can be concatenated into one table):

    name          stable identifier, unique in its file ("impact_esp+_rtf")
    label         what was measured, in words
    value         the figure (a finite number) in ``unit``
    unit          one of ``UNITS``
    target        the figure the project aims at (">= 2x", "<= 200 us") or null
    skeleton      the ceiling of the same design in pydrake, measured in the same run
                  (``benchmarks/skeletons.py``, at the diagram's integrator steps), in ``unit``, or null
    bare_plant    the plant alone (the same integrator, no Python systems), same run, in ``unit``, or null
    details       further numbers of the measurement ({"steps": 20000, ...}; a non-finite one as null)
    benchmark     the script's name; pydrake: the drake wheel's version; python
    cpu_model     /proc/cpuinfo's "model name" (else platform.processor()); cores: os.cpu_count()
    load_average  os.getloadavg() (1, 5, 15 min) when the run started and when it ended
                  (``load_start``, ``load_end``): the machine may be shared
    date          when the run started, ISO 8601 in UTC (seconds)

``validate_figure`` checks one figure and ``load`` reads a file back, both raise ValueError on a
record that does not follow the format.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import re
import sys
import time
from pathlib import Path

SCHEMA = 1
DEFAULT_OUT = "out/benchmarks"
#: the units a figure may have (a real-time factor is simulated time over wall time)
UNITS = ("x real time", "s", "ms", "us", "min", "trials/s")
RTF = "x real time"
_NAME = re.compile(r"^[a-z0-9][a-z0-9_.+-]*$")
#: fields of every figure and their types (``None`` allowed where the tuple holds ``type(None)``)
FIELDS = {
    "name": (str,), "label": (str,), "value": (int, float), "unit": (str,), "target": (str, type(None)),
    "skeleton": (int, float, type(None)), "bare_plant": (int, float, type(None)), "details": (dict,),
    "benchmark": (str,), "pydrake": (str,), "python": (str,), "cpu_model": (str,), "cores": (int,),
    "load_start": (list,), "load_end": (list,), "date": (str,),
}


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else ``platform.processor()`` or the machine."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def pydrake_version() -> str:
    """The installed drake wheel's version (pydrake itself carries none)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drake")
    except PackageNotFoundError:
        return "unknown"


def _load_average() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def add_out_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--out DIR`` option every benchmark script has."""
    parser.add_argument("--out", default=DEFAULT_OUT,
                        help=f"folder of the JSON record <benchmark>.json (default {DEFAULT_OUT})")


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} must be a finite number")
    return float(value)


def validate_figure(fig: dict) -> dict:
    """``fig`` if it follows the record format (module docstring), else ValueError naming the field."""
    if not isinstance(fig, dict):
        raise ValueError(f"figure = {fig!r} must be a dict")
    missing = sorted(set(FIELDS) - set(fig))
    if missing:
        raise ValueError(f"figure {fig.get('name')!r} lacks the fields {missing}")
    for key, types in FIELDS.items():
        if not isinstance(fig[key], types) or (isinstance(fig[key], bool) and bool not in types):
            raise ValueError(f"figure {fig['name']!r}: {key} = {fig[key]!r} must be of type "
                             f"{' or '.join(t.__name__ for t in types)}")
    if not _NAME.match(fig["name"]):
        raise ValueError(f"name = {fig['name']!r} must match {_NAME.pattern}")
    if fig["unit"] not in UNITS:
        raise ValueError(f"figure {fig['name']!r}: unit = {fig['unit']!r} is not one of {UNITS}")
    _finite(f"figure {fig['name']!r}: value", fig["value"])
    if fig["value"] <= 0:
        raise ValueError(f"figure {fig['name']!r}: value = {fig['value']!r} must be > 0 (times and rates)")
    for key in ("skeleton", "bare_plant"):
        if fig[key] is not None:
            _finite(f"figure {fig['name']!r}: {key}", fig[key])
            if fig[key] <= 0:
                raise ValueError(f"figure {fig['name']!r}: {key} = {fig[key]!r} must be > 0")
            if fig["unit"] != RTF:
                raise ValueError(f"figure {fig['name']!r}: {key} given for unit {fig['unit']!r}; ceilings are "
                                 f"real-time factors ({RTF!r})")
    if fig["cores"] < 1:
        raise ValueError(f"figure {fig['name']!r}: cores = {fig['cores']!r} must be >= 1")
    for key in ("load_start", "load_end"):
        if len(fig[key]) not in (0, 3):
            raise ValueError(f"figure {fig['name']!r}: {key} = {fig[key]!r} must hold the 1, 5 and 15 min loads")
        for x in fig[key]:
            _finite(f"figure {fig['name']!r}: {key}", x)
    try:
        date = datetime.datetime.fromisoformat(fig["date"])
    except ValueError:
        raise ValueError(f"figure {fig['name']!r}: date = {fig['date']!r} is not ISO 8601") from None
    if date.tzinfo is None:
        raise ValueError(f"figure {fig['name']!r}: date = {fig['date']!r} has no time zone")
    for k, v in fig["details"].items():
        if not isinstance(k, str) or not isinstance(v, (int, float, str, bool, list, type(None))) or (
                isinstance(v, float) and not math.isfinite(v)):
            raise ValueError(f"figure {fig['name']!r}: details[{k!r}] = {v!r} must be a finite number, a string, "
                             "a list or None")
    return fig


def _detail(v):
    """A detail as JSON holds it: numpy scalars as Python numbers, a non-finite float as None
    (a mean over no cycles, say)."""
    if hasattr(v, "item") and not isinstance(v, (list, str)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        return [_detail(x) for x in v]
    return v


def _number(v):
    """A figure as JSON holds it: a Python float (numpy scalars and ints converted), None kept,
    anything else left for ``validate_figure`` to reject."""
    if hasattr(v, "item") and not isinstance(v, (list, str)):
        v = v.item()
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v


class Recorder:
    """The figures of one benchmark run. ``benchmark``: the script's name (the file's stem);
    ``settings``: the options it ran with (``vars(args)`` without ``out``). The machine, the
    drake version, the load and the date are taken when the recorder is made (the run's start)."""

    def __init__(self, benchmark: str, settings: dict | None = None):
        if not isinstance(benchmark, str) or not _NAME.match(benchmark):
            raise ValueError(f"benchmark = {benchmark!r} must match {_NAME.pattern}")
        self.benchmark = benchmark
        self.settings = {k: v for k, v in (settings or {}).items() if k != "out"}
        self.figures: list[dict] = []
        self._t0 = time.perf_counter()
        self._run = {"benchmark": benchmark, "pydrake": pydrake_version(), "python": platform.python_version(),
                     "cpu_model": cpu_model(), "cores": os.cpu_count() or 1, "load_start": _load_average(),
                     "date": datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()}

    def add(self, name: str, value: float, unit: str, label: str, *, target: str | None = None,
            skeleton: float | None = None, bare_plant: float | None = None, **details) -> dict:
        """Add one figure (fields: module docstring); ``details``: further numbers of it. Returns it."""
        if any(f["name"] == name for f in self.figures):
            raise ValueError(f"name = {name!r} is already a figure of {self.benchmark!r}")
        value, skeleton, bare_plant = (_number(v) for v in (value, skeleton, bare_plant))
        fig = {"name": name, "label": label, "value": value, "unit": unit, "target": target,
               "skeleton": skeleton, "bare_plant": bare_plant,
               "details": {k: _detail(v) for k, v in details.items()},
               **self._run, "load_end": []}
        validate_figure(dict(fig, load_end=self._run["load_start"]))
        self.figures.append(fig)
        return fig

    def document(self) -> dict:
        """The JSON document of the run so far (the load at its end taken now)."""
        end = _load_average()
        return {"schema": SCHEMA, "benchmark": self.benchmark,
                "command": " ".join([f"benchmarks/{self.benchmark}.py", *sys.argv[1:]]),
                "settings": self.settings, "wall_time_s": round(time.perf_counter() - self._t0, 1),
                "figures": [dict(f, load_end=end) for f in self.figures]}

    def write(self, out: str | os.PathLike = DEFAULT_OUT) -> Path:
        """Write ``out/<benchmark>.json`` (the folder made if needed) and print where; returns the path."""
        if not self.figures:
            raise ValueError(f"benchmark {self.benchmark!r} has no figures to write")
        doc = self.document()
        for fig in doc["figures"]:
            validate_figure(fig)
        path = Path(out) / f"{self.benchmark}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
        print(f"wrote {path} ({len(doc['figures'])} figures, {doc['wall_time_s']:.0f} s)")
        return path


def load(path: str | os.PathLike) -> dict:
    """A benchmark record file, checked (``validate_figure`` on every figure, unique names)."""
    doc = json.loads(Path(path).read_text())
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ValueError(f"{path}: schema = {doc.get('schema') if isinstance(doc, dict) else doc!r} is not {SCHEMA}")
    for key, types in (("benchmark", str), ("command", str), ("settings", dict), ("wall_time_s", (int, float)),
                       ("figures", list)):
        if not isinstance(doc.get(key), types):
            raise ValueError(f"{path}: {key} = {doc.get(key)!r} must be of type {types}")
    names = [validate_figure(f)["name"] for f in doc["figures"]]
    if len(set(names)) != len(names):
        raise ValueError(f"{path}: figure names repeat: {sorted(n for n in names if names.count(n) > 1)}")
    if not names:
        raise ValueError(f"{path}: no figures")
    if any(f["benchmark"] != doc["benchmark"] for f in doc["figures"]):
        raise ValueError(f"{path}: a figure names another benchmark than {doc['benchmark']!r}")
    return doc


def load_all(folder: str | os.PathLike) -> dict[str, dict]:
    """Every ``*.json`` record of ``folder``, by benchmark name (ValueError if there is none)."""
    paths = sorted(Path(folder).glob("*.json"))
    if not paths:
        raise ValueError(f"folder = {str(folder)!r} holds no benchmark records (*.json)")
    docs = {}
    for p in paths:
        doc = load(p)
        docs[doc["benchmark"]] = doc
    return docs
