"""Markdown tables stay tables: a ``|`` in a header or a cell (``peak |u|``, ``|lambda|``, a
reason quoting ``|F|``) is escaped by the one helper every table writer uses."""
import re
from types import SimpleNamespace

import numpy as np
import pytest

from diagrams.catching.monte_carlo import online_table_markdown
from diagrams.dribbling.elastic_arm_study import PredictionRow, format_table
from diagrams.esp.figures import settle_table_markdown
from systems.common.failures import CATCHING
from systems.common.markdown import md_cell, md_table


def _cells(line: str) -> list:
    """The cells of one GFM table row: split at the bars that are not escaped."""
    assert line.startswith("|") and line.endswith("|"), line
    return [c.strip() for c in re.split(r"(?<!\\)\|", line[1:-1])]


def _columns(table: str) -> list:
    rows = [line for line in table.splitlines() if line.startswith("|")]
    return [len(_cells(line)) for line in rows]


def test_md_cell_escapes_bars_and_line_breaks():
    assert md_cell("peak |u| [Nm]") == r"peak \|u\| [Nm]"
    assert md_cell(r"already \| escaped") == r"already \| escaped"
    assert md_cell("two\nlines") == "two lines"
    assert md_cell(1.5) == "1.5"


def test_md_table_keeps_every_row_as_wide_as_the_header():
    t = md_table(["a |x|", "b"], [["|F| < 3 N", 2], ["ok", "x|y"]])
    assert _columns(t) == [2, 2, 2, 2]
    assert _cells(t.splitlines()[2]) == [r"\|F\| < 3 N", "2"]
    with pytest.raises(ValueError, match="row 0 has 1 cells, the header 2"):
        md_table(["a", "b"], [["only one"]])


def test_impact_settle_table_has_a_column_per_controller():
    run = SimpleNamespace(settle_time=0.21, failure=None, settled=True, peak_torque=np.array([30.0, 20, 10, 5, 1]))
    res = {(c, s): run for c in ("esp", "esp+", "tomei") for s in ("soft", "medium")}
    table = settle_table_markdown(res, ("esp", "esp+", "tomei"), ("soft", "medium"))
    assert _columns(table) == [4] * 4       # header, separator, two stiffnesses
    assert r"peak \|u\|" in table


def test_elastic_arm_prediction_table_survives_bars_in_its_text():
    sim = dict(period=0.52, contact_duration=0.1, onset_phase=0.2, apex=1.0, F_max=20.0, P_max=50.0)
    pred = dict(contact_duration=0.1, onset_phase=0.2, apex=1.0, F_max=20.0, P_max=40.0, stable=True,
                spectral_radius=0.85)
    rows = [PredictionRow(sigma_deg=0.0, simulated=sim, failure=None, reason=None, P_max_no_ball=10.0, K_H=200.0,
                          predicted=pred),
            PredictionRow(sigma_deg=5.0, simulated=sim, failure="controller", reason="|eta| diverged at t = 0.31 s",
                          P_max_no_ball=10.0, K_H=300.0, predicted=pred)]
    table = format_table(rows)
    assert _columns(table) == [10] * 4
    assert r"(\|lambda\|)" in table


def test_online_table_cells_are_escaped():
    r = dict(successes=1, trials=2, rate=0.5, ci95=(0.1, 0.9), failures=dict.fromkeys(CATCHING, 0))
    table = online_table_markdown([dict(spread="a | b", sigma=0.003, offline=r, online=r)])
    assert _columns(table) == [6] * 3
