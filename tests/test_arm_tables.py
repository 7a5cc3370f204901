"""Success tables of the 7-DoF arm catch (route "arm3d" of run_success_rates, arm_success_table):
batching on any executor, the journal, the camera-noise conversion, bad input.

The structural tests throw 30 deg off in azimuth: the ball passes more than a metre beside the arm
and the planner names the throw "unreachable" from its first estimate (about 5 s per trial on the
loaded 2-core machine; the dask and grid tests run 4 and 3 trials: slow-marked). The dask test
adds two caught throws of the paper-U1 analogue.
"""
import math

import numpy as np
import pytest

from diagrams.catching.arm3d import NOMINAL_ARRIVAL, ThrowSpread3D
from diagrams.catching.monte_carlo import (
    ARM_PAPER_U1,
    ARM_TABLE_SPREADS,
    arm_pixel_sigma,
    arm_table_markdown,
    catch_depth,
    run_success_rates,
    wilson_interval,
)
from diagrams.catching.online import ThrowSpread
from systems.catching.camera import CameraParams
from systems.catching.stereo import StereoParams, project, triangulate
from systems.common.failures import ARM_CATCHING

#: A spread of throws that all pass far beside the arm.
ASIDE = ThrowSpread3D(speed=0.01, azimuth_deg=1.0, elevation_deg=1.0, position=0.0, d_azimuth_deg=30.0)


def _record(r):
    return {k: v for k, v in r.items() if k not in ("wall_time", "measured_solve_times")}


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        x, y = _record(x), _record(y)
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], np.ndarray):
                np.testing.assert_array_equal(x[k], y[k])
            elif k == "throw":
                assert x[k].keys() == y[k].keys()
                for kk in x[k]:
                    np.testing.assert_array_equal(x[k][kk], y[k][kk])
            else:
                assert x[k] == y[k], k


@pytest.mark.slow
def test_arm_route_gives_the_serial_result_on_a_dask_cluster_and_names_the_failures():
    """A throw of the paper-U1 analogue (caught: its plans cross the process boundary) and one far
    beside the arm (``unreachable``) on a dask cluster of two worker processes give the serial
    records exactly."""
    distributed = pytest.importorskip("dask.distributed")
    runs = dict(caught=dict(route="arm3d", trials=1, seed=5, throw=ARM_PAPER_U1, batch_size=1),
                aside=dict(route="arm3d", trials=1, seed=3, throw=ASIDE, batch_size=1))
    serial = {k: run_success_rates(**kw)["online"] for k, kw in runs.items()}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        parallel = {k: run_success_rates(**kw, executor=client.get_executor())["online"] for k, kw in runs.items()}
    for k in runs:
        _same(serial[k]["results"], parallel[k]["results"])
    caught = serial["caught"]
    assert caught["successes"] == 1 and caught["failures"]["ok"] == 1
    assert all(r["plans_ok"] >= 1 for r in caught["results"])
    aside = serial["aside"]
    assert aside["trials"] == 1 and aside["successes"] == 0 and aside["rate"] == 0.0
    assert set(aside["failures"]) == {"ok", *ARM_CATCHING}
    assert aside["failures"]["unreachable"] == 1 and aside["failures"]["ok"] == 0
    assert aside["ci95"] == wilson_interval(0, 1)
    assert all(r["plans"] >= 1 and r["plans_ok"] == 0 for r in aside["results"])


def test_arm_route_resumes_its_journal(tmp_path):
    journal = tmp_path / "arm.jsonl"
    kw = dict(route="arm3d", trials=2, seed=4, throw=ASIDE, batch_size=1, journal=journal)
    full = run_success_rates(**kw)["online"]
    lines = journal.read_text().splitlines()
    assert len(lines) == 1 + 2
    journal.write_text("\n".join(lines[:2]) + "\n")   # interrupted after the first batch
    resumed = run_success_rates(**kw, resume=True)["online"]
    _same(full["results"], resumed["results"])
    assert len(journal.read_text().splitlines()) == 1 + 2


def test_camera_noise_at_the_catch_depth_is_the_rigs_triangulation_noise():
    """arm_pixel_sigma inverts sigma_Z = sqrt(2) Z^2 sigma / (f b) at the catch depth; the
    triangulation covariance at the nominal arrival point (first-order propagation of the pixel
    noise, J^T J) gives back exactly that standard deviation along the rig's axis (the depth
    of a rectified pair comes from the disparity alone, on the axis or off it)."""
    rig = StereoParams()
    (R, left), (_, right) = rig.camera_poses()
    axis = np.subtract(rig.rig_target, rig.rig_position)
    depth = float(np.subtract(NOMINAL_ARRIVAL, rig.rig_position) @ axis / np.linalg.norm(axis))
    assert catch_depth(rig) == pytest.approx(depth, rel=1e-12) and depth > 0
    for sigma in (0.001, 0.003, 0.01):
        px = arm_pixel_sigma(sigma, rig)
        cam = StereoParams(pixel_sigma=px)
        assert cam.depth_sigma(catch_depth(rig)) == pytest.approx(sigma, rel=1e-12)
        p, P = triangulate(cam, project(cam, NOMINAL_ARRIVAL)[0])
        np.testing.assert_allclose(p, NOMINAL_ARRIVAL, atol=1e-9)
        assert math.sqrt(R[:, 2] @ P @ R[:, 2]) == pytest.approx(sigma, rel=1e-9)
        assert np.sqrt(np.linalg.eigvalsh(P).max()) >= sigma * (1 - 1e-9)


def test_table_spreads_are_the_u1_analogue_human_like_and_twice_that():
    (_, u1), (_, human), (_, double) = ARM_TABLE_SPREADS
    assert u1 == ARM_PAPER_U1 and human == ThrowSpread3D()
    assert (u1.speed, u1.azimuth_deg, u1.elevation_deg, u1.position) == (0.01, 0.5, 0.5, 0.0)
    for name in ("speed", "azimuth_deg", "elevation_deg", "position"):
        assert getattr(double, name) == pytest.approx(2 * getattr(human, name))


def test_arm_table_markdown_counts_every_failure_by_name():
    cell = dict(successes=1, trials=4, rate=0.25, ci95=wilson_interval(1, 4),
                failures={"ok": 1, "unreachable": 2, "planner": 0, "bounced_out": 1, "dropped": 0})
    md = arm_table_markdown([dict(spread="s", sigma=0.003, offline=cell, online=cell)])
    assert "unreachable, arm planner, bounced out, dropped" in md
    row = md.splitlines()[2].strip("|").split("|")
    assert row[1].strip() == "3" and "1/4 (25 %" in row[2]
    assert [int(n) for n in row[4].split(",")] == [2, 0, 1, 0]


@pytest.mark.parametrize("kw, match", [
    (dict(throw=ThrowSpread()), "throw must be a ThrowSpread3D"),
    (dict(cameras=CameraParams()), "cameras must be a StereoParams"),
    (dict(trials=0), "trials = 0"),
    (dict(batch_size=0), "batch_size = 0"),
])
def test_arm_route_refuses_bad_input_before_any_trial(kw, match):
    with pytest.raises(ValueError, match=match):
        run_success_rates(route="arm3d", **kw)


def test_camera_noise_needs_the_catch_point_in_front_of_the_rig():
    with pytest.raises(ValueError, match="in front of the rig"):
        arm_pixel_sigma(0.003, StereoParams(rig_target=(-3.0, 0.0, 1.6)))


@pytest.mark.slow
def test_arm_table_cells_are_the_runs_of_run_success_rates(tmp_path):
    """Each online cell of the grid (its batches round robin over the cells, one journal) holds
    the trials run_success_rates gives for that spread and camera noise, with the rig's pixel
    noise for that depth noise at the catch."""
    from diagrams.catching.monte_carlo import arm_success_table

    table = arm_success_table(trials=1, sigmas=(0.001, 0.01), spreads=(("aside", ASIDE),), seed=7, batch_size=1,
                              offline=False, journal=tmp_path / "j.jsonl")
    assert [r["sigma"] for r in table["rows"]] == [0.001, 0.01] and all(r["offline"] is None for r in table["rows"])
    for row in table["rows"]:
        cam = StereoParams(pixel_sigma=arm_pixel_sigma(row["sigma"], StereoParams()))
        direct = run_success_rates(route="arm3d", replan=True, throw=ASIDE, cameras=cam, trials=1, seed=7)["online"]
        _same(row["online"]["results"], direct["results"])
        assert row["online"]["failures"] == direct["failures"]
    # different camera noise, the same throw
    a, b = (r["online"]["results"][0] for r in table["rows"])
    np.testing.assert_array_equal(a["true_release"], b["true_release"])
    assert len((tmp_path / "j.jsonl").read_text().splitlines()) == 1 + 2
    assert "not run" in table["markdown"]


def test_offline_route_follows_the_nominal_plan_without_re_planning():
    """replan=False: the arm follows the plan made before the throw for the nominal throw and
    never re-plans; a throw 30 deg aside is then missed ("dropped": the ball never touches the
    box), where the online route names it "unreachable"."""
    off = run_success_rates(route="arm3d", replan=False, trials=1, seed=3, throw=ASIDE)
    assert set(off) == {"offline"}
    (r,) = off["offline"]["results"]
    assert r["plans"] == 0 and r["failure"] == "dropped" and off["offline"]["failures"]["dropped"] == 1
    on = run_success_rates(route="arm3d", replan=True, trials=1, seed=3, throw=ASIDE)["online"]["results"][0]
    np.testing.assert_array_equal(r["true_release"], on["true_release"])
    assert on["failure"] == "unreachable"
