"""Benchmarks as data: the committed records, the pages generated from them, and the JSON writer.

The README's benchmark summary and docs/benchmarks.md must be exactly what ``benchmarks/report.py``
renders from ``benchmarks/results/*.json`` (nobody types the table by hand); every record follows
the format of ``benchmarks/record.py`` with sane values; every benchmark script writes a record
and has a committed one. No benchmark is run here (the records are read, the writer is fed by hand).
"""
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
if str(BENCHMARKS) not in sys.path:     # benchmarks/ is a folder of scripts, not a package
    sys.path.insert(0, str(BENCHMARKS))

import record  # noqa: E402
import report  # noqa: E402

#: the scripts that write a record: Recorder("<name>", ...) in benchmarks/<name>.py
SCRIPTS = sorted(p.stem for p in BENCHMARKS.glob("*.py") if re.search(r'Recorder\("' + p.stem + '"', p.read_text()))
#: plausible ranges per unit (a figure outside is a unit error: ms written as s, a factor as a percent)
RANGES = {record.RTF: (1e-3, 1e4), "s": (1e-4, 3600.0), "ms": (1e-3, 1e5), "us": (0.01, 1e6), "min": (0.01, 600.0),
          "trials/s": (0.01, 1e6)}


@pytest.fixture(scope="module")
def docs():
    return record.load_all(report.RESULTS)


def test_the_scripts_that_write_records_are_the_benchmarks():
    """Every script that writes a record is one ``make benchmarks`` runs (the Makefile's list), and
    the other way round."""
    assert set(SCRIPTS) == {"dribbling_1dof", "esp", "catching", "catching_latency", "dribbling_arm",
                            "dribbling_arm_spread", "dribbling_elastic_arm", "arm_catch_planner", "catching_arm3d"}
    make = (ROOT / "Makefile").read_text().replace("\\\n", " ")
    listed = re.search(r"^BENCHMARKS := (.*)$", make, re.M).group(1).split()
    assert sorted(listed) == SCRIPTS


def test_every_benchmark_script_has_a_committed_record_from_its_normal_settings(docs):
    assert sorted(docs) == SCRIPTS
    for name, doc in docs.items():
        assert doc["command"].startswith(f"benchmarks/{name}.py"), doc["command"]
        assert not doc["settings"].get("quick", False), f"{name}: the reference record is a --quick run"
        assert doc["wall_time_s"] > 0


def test_every_record_has_the_required_fields_with_sane_values(docs):
    for name, doc in docs.items():
        for f in doc["figures"]:
            assert set(record.FIELDS) <= set(f), (name, f["name"])
            assert record.validate_figure(f) is f
            lo, hi = RANGES[f["unit"]]
            for key in ("value", "skeleton", "bare_plant"):
                if f[key] is not None:
                    assert lo <= f[key] <= hi, (name, f["name"], key, f[key], f["unit"])
            assert re.fullmatch(r"\d+\.\d+(\.\d+)?", f["pydrake"]), f["pydrake"]
            assert f["cpu_model"].strip() and f["cores"] >= 1
            assert len(f["load_start"]) == len(f["load_end"]) == 3
            assert f["date"] == doc["figures"][0]["date"]   # one run per file


def test_real_time_factors_are_measured_beside_their_ceilings(docs):
    """The figure's diagrams: every one with a skeleton and most with a bare plant, in the same run."""
    figs = report._figures(docs)
    for b, name, _ in report.SUMMARY:
        f = figs[b, name]
        if f["unit"] == record.RTF:
            assert f["skeleton"] is not None, (b, name)
    with_bare = [k for k, f in figs.items() if f["bare_plant"] is not None]
    assert len(with_bare) >= 5, with_bare


def test_the_readme_summary_is_what_the_records_give(docs):
    readme = report.README.read_text()
    assert readme.count(report.START) == 1 and readme.count(report.END) == 1
    inside = readme.split(report.START)[1].split(report.END)[0]
    assert inside == "\n" + report.summary_block(docs), "README.md: run python benchmarks/report.py"
    rows = [line for line in inside.splitlines() if line.startswith("| ") and not line.startswith("| benchmark")]
    assert 1 <= len(rows) <= report.MAX_SUMMARY_ROWS


def test_the_docs_page_is_what_the_records_give(docs):
    text = report.page(docs, report.TEMPLATE.read_text())
    assert report.PAGE.read_text() == text, "docs/benchmarks.md: run python benchmarks/report.py"
    # every figure of every record is on the page, with its value as the tables print it
    for doc in docs.values():
        for f in doc["figures"]:
            assert f"(`{f['name']}`) | {report.fmt(f['value'], f['unit'])} |" in text, f["name"]
    assert "](benchmarks.png)" in text and (report.PAGE.parent / "benchmarks.png").is_file()
    assert not re.search(r"issue \d+|before:", text, re.IGNORECASE)


def test_report_check_mode_passes_on_the_committed_files():
    r = subprocess.run([sys.executable, str(BENCHMARKS / "report.py"), "--check"], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_a_hand_edited_record_changes_the_rendering(docs, tmp_path):
    """The pages follow the records: a changed value, a missing summary figure and a stale README fail."""
    doc = json.loads(json.dumps(docs["esp"]))
    f = next(f for f in doc["figures"] if f["name"] == "impact_esp+_rtf")
    f["value"] = f["value"] * 1.5 + 0.1
    changed = dict(docs, esp=doc)
    assert report.summary_block(changed) != report.summary_block(docs)
    assert report.fmt(f["value"], f["unit"]) in report.page(changed, report.TEMPLATE.read_text())
    doc["figures"].remove(f)
    with pytest.raises(ValueError, match="impact_esp"):
        report.summary_block(changed)
    with pytest.raises(ValueError, match="markers|must hold"):
        report.readme_with("no markers here", "x")
    assert report.readme_with(f"a\n{report.START}\nold\n{report.END}\nb", "new\n") == \
        f"a\n{report.START}\nnew\n{report.END}\nb"


def test_the_figure_is_drawn_from_the_records(docs, tmp_path):
    path = report.figure(docs, tmp_path / "b.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_the_writer_writes_what_it_was_given(tmp_path):
    rec = record.Recorder("demo_bench", {"quick": False, "repeat": 3, "out": str(tmp_path)})
    import numpy as np

    rec.add("loop_rtf", np.float64(2.5), record.RTF, "a loop", target=">= 2x", skeleton=np.float32(10.0),
            bare_plant=1.2, steps=np.int64(2222))
    rec.add("tick", 185.0, "us", "a tick", mean_apex=float("nan"), solves=[1.5, 2.0])
    path = rec.write(tmp_path / "sub")
    assert path == tmp_path / "sub" / "demo_bench.json"
    doc = record.load(path)
    assert doc["benchmark"] == "demo_bench" and doc["settings"] == {"quick": False, "repeat": 3}
    a, b = doc["figures"]
    assert (a["name"], a["value"], a["unit"], a["skeleton"], a["bare_plant"], a["target"], a["details"]) == \
        ("loop_rtf", 2.5, record.RTF, 10.0, 1.2, ">= 2x", {"steps": 2222})
    assert (b["skeleton"], b["bare_plant"], b["target"]) == (None, None, None)
    assert b["details"] == {"mean_apex": None, "solves": [1.5, 2.0]}   # valid JSON: no NaN
    assert a["cores"] >= 1 and a["cpu_model"] == record.cpu_model() and a["pydrake"] == record.pydrake_version()
    assert a["date"].endswith("+00:00") and len(a["load_start"]) == 3


@pytest.mark.parametrize("bad, match", [
    (dict(unit="x"), "unit"),
    (dict(value=math.nan), "value"),
    (dict(value=-1.0), "value"),
    (dict(skeleton=0.0), "skeleton"),
    (dict(unit="us", skeleton=3.0), "skeleton"),
    (dict(name="Bad Name"), "name"),
])
def test_the_writer_rejects_bad_figures(bad, match):
    rec = record.Recorder("demo_bench")
    kw = dict(name="ok", value=1.0, unit=record.RTF, label="a loop")
    kw.update(bad)
    with pytest.raises(ValueError, match=match):
        rec.add(kw.pop("name"), kw.pop("value"), kw.pop("unit"), kw.pop("label"), **kw)


def test_the_reader_rejects_a_broken_file(tmp_path):
    rec = record.Recorder("demo_bench")
    rec.add("tick", 185.0, "us", "a tick")
    path = rec.write(tmp_path)
    doc = json.loads(path.read_text())
    del doc["figures"][0]["cpu_model"]
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="cpu_model"):
        record.load(path)
    rec.figures.clear()
    with pytest.raises(ValueError, match="no figures"):
        rec.write(tmp_path)
    with pytest.raises(ValueError, match="already"):
        rec.add("t", 1.0, "s", "x")
        rec.add("t", 1.0, "s", "x")


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_script_has_the_out_option(script):
    r = subprocess.run([sys.executable, str(BENCHMARKS / f"{script}.py"), "--help"], capture_output=True, text=True,
                       cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr
    assert "--out" in r.stdout and record.DEFAULT_OUT in r.stdout
