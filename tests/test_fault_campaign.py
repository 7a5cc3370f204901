"""The fault campaign (diagrams/dribbling/faults.py): its rows, its bad input, its plant faults'
mechanisms on the loops and the dask route giving the serial result. Runs are short (the full
campaign is the CLI's ``fault-campaign``)."""
import math

import numpy as np
import pytest

from diagrams.dribbling.arm import MISSED_CONTACT_LIFT, simulate_dribbling_planar
from diagrams.dribbling.faults import (
    FAULTS,
    LOOP_FAULTS,
    ROW_KEYS,
    first_levels,
    markdown_table,
    run_fault_campaign,
    survival,
    survival_table,
)
from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
from systems.dribbling.controller import DribblingControllerParams
from systems.dribbling.model_errors import ModelErrors

TINY = [("dropout", 0.1), ("ball_mass", -0.1)]


def test_rows_have_the_stated_keys_and_consistent_outcomes():
    rows = run_fault_campaign("one_dof", [("noise", 1.0), ("latency", 0.005), ("floor_cor", -0.1)], seeds=(0, 1),
                              duration=3.0)
    assert [(r["fault"], r["seed"]) for r in rows] == [(f, s) for f in ("noise", "latency", "floor_cor") for s in (0, 1)]
    for r in rows:
        assert tuple(r) == ROW_KEYS and r["loop"] == "one_dof"
        assert r["kept"] == (r["failure"] is None)
        assert math.isnan(r["lost_time"]) == r["kept"]
        assert r["peak_force"] > 0 and r["peak_power"] > 0 and r["rms"] >= 0
    # the COR error is a plant fault: no randomness, both seeds give one outcome
    cor = [r for r in rows if r["fault"] == "floor_cor"]
    assert cor[0]["kept"] == cor[1]["kept"] and cor[0]["rms"] == cor[1]["rms"]
    # the noise is seeded: two seeds, two estimates
    noise = [r for r in rows if r["fault"] == "noise"]
    assert noise[0]["rms"] != noise[1]["rms"]
    text = markdown_table(rows)
    assert text.count("\n") == len(rows) + 2
    assert "| one_dof |" in survival_table(rows)
    assert set(survival(rows)) == {("one_dof", f) for f in ("noise", "latency", "floor_cor")}


def test_first_levels_are_the_smallest_of_each_supported_fault():
    assert first_levels("lwr")[:4] == [("noise", 1.0), ("dropout", 0.01), ("latency", 0.001), ("bias", 1.0)]
    assert ("ball_mass", 0.1) in first_levels("elastic") and ("ball_mass", -0.1) in first_levels("elastic")
    assert all(f in LOOP_FAULTS["planar"] for f, _ in first_levels("planar"))
    assert set(FAULTS) == {"noise", "dropout", "latency", "bias", "torque_limit", "ball_mass", "floor_cor",
                           "finger_stiffness", "push", "missed_bounce"}


@pytest.mark.parametrize("faults, match", [
    ([("dropout", 1.0)], r"dropout level = 1\.0 is outside the valid range \[0, 1\)"),
    ([("dropout", -0.01)], "dropout level"),
    ([("latency", 0.0015)], "SensorFaultParams.latency"),
    ([("latency", 0.5)], "latency level"),
    ([("noise", -1.0)], "noise level"),
    ([("bias", 1e3)], "bias level"),
    ([("ball_mass", -1.0)], "ball_mass level"),
    ([("missed_bounce", 1.0)], "not a fault of loop 'one_dof'"),
    ([("torque_limit", -0.2)], "not a fault of loop 'one_dof'"),
    ([("wind", 1.0)], "not a fault of loop 'one_dof'"),
    ([("noise",)], "not a .name, level. pair"),
])
def test_bad_faults_raise_before_running(faults, match):
    with pytest.raises(ValueError, match=match):
        run_fault_campaign("one_dof", faults, duration=1.0)


def test_an_unknown_fault_names_the_loops_faults_on_one_line():
    with pytest.raises(ValueError) as err:
        run_fault_campaign("planar", [("torque_limit", -0.2)])
    msg = str(err.value)
    assert "\n" not in msg and all(f in msg for f in LOOP_FAULTS["planar"])


@pytest.mark.parametrize("kw, match", [(dict(loop="rigid"), "loop = 'rigid'"), (dict(seeds=(-1,)), r"seeds\[i\]"),
                                       (dict(duration=0.0), "duration"), (dict(seeds=()), "seeds")])
def test_bad_arguments_raise(kw, match):
    args = dict(loop="one_dof", faults=TINY, seeds=(0,), duration=1.0) | kw
    with pytest.raises(ValueError, match=match):
        run_fault_campaign(args.pop("loop"), args.pop("faults"), **args)


def test_resume_returns_the_journal_rows(tmp_path):
    path = tmp_path / "j.jsonl"
    rows = run_fault_campaign("one_dof", TINY, duration=1.5, journal=path)
    assert len(path.read_text().splitlines()) == len(TINY) + 1
    again = run_fault_campaign("one_dof", TINY, duration=1.5, journal=path, resume=True)
    assert repr(again) == repr(rows)     # repr: the floats bit for bit, NaN equal to NaN
    with pytest.raises(ValueError, match="duration"):
        run_fault_campaign("one_dof", TINY, duration=2.0, journal=path, resume=True)


def test_a_dask_local_cluster_gives_the_serial_rows():
    distributed = pytest.importorskip("dask.distributed")
    kw = dict(seeds=(0, 3), duration=1.5)
    serial = run_fault_campaign("one_dof", TINY, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        parallel = run_fault_campaign("one_dof", TINY, executor=client.get_executor(), **kw)
    assert repr(parallel) == repr(serial)


def test_one_dof_model_errors_change_the_ball_not_the_observer():
    """A heavier true ball: the same observer gains (designed for the model), a larger peak force
    on the hand in the first contact (the same hand, a heavier ball thrown at the same speed)."""
    kw = Dribble1DofScenario(duration=0.6).simulate_kwargs()
    nominal = simulate_dribbling_1dof(**kw)
    heavy = simulate_dribbling_1dof(**kw, model_errors=ModelErrors(ball_mass=0.1))
    assert heavy.metadata["gains"] == nominal.metadata["gains"]
    assert np.max(-heavy.contact_force) > np.max(-nominal.contact_force) * 1.02
    with pytest.raises(ValueError, match="torque_limit"):
        simulate_dribbling_1dof(**kw, model_errors=ModelErrors(torque_limit=-0.2))


def test_planar_push_and_missed_contact_act_on_the_plant():
    """The push adds dv_x to the ball's velocity at t (the ball starts in the y-z plane: v_x = 0
    before); a missed contact lifts the hand by MISSED_CONTACT_LIFT over one period, during
    which the hand has no contact."""
    T = DribblingControllerParams().hand.T
    r = simulate_dribbling_planar(duration=0.3, ball_push=(0.2, 0.3, 0.0), missed_contacts=(0.15,))
    t = r.t
    vx = r.ball_velocity[:, 0]
    assert np.all(np.abs(vx[t < 0.2 - 1e-9]) < 1e-9)
    assert vx[np.searchsorted(t, 0.2005)] == pytest.approx(0.3, abs=0.02)
    nominal = simulate_dribbling_planar(duration=0.3)
    dz = r.hand_pose[:, 2] - nominal.hand_pose[:, 2]
    inside = (t >= 0.15 + 1e-9) & (t < 0.15 + T - 1e-9)
    # (the hand follows the ball, which the lift changes: within 5 mm of the lift)
    assert np.allclose(dz[inside], MISSED_CONTACT_LIFT, atol=5e-3) and np.allclose(dz[t < 0.15 - 1e-9], 0.0, atol=1e-9)
    assert np.all(r.contact_flags[inside, 1] == 0.0)
    assert np.any(nominal.contact_flags[inside, 1] > 0.5)    # the nominal hand touched the ball there


def test_planar_sensor_fault_noise_is_stated_to_the_observer():
    """A noisy SensorFault on the planar loop's wrench sets the observer's noise model: its
    pre-filter is the one derived from that noise (``pre_filter_for_noise``), 200 Hz without."""
    from systems.dribbling.contact import FingerParams
    from systems.dribbling.observer3d import PRE_FILTER_MAX_HZ, BallObserver3D, with_wrench_noise
    from systems.sensing.sensor_faults import SensorFaultParams

    noisy = SensorFaultParams(noise_std=(0.5, 0.5, 0.5, 0.05, 0.05, 0.05), seed=1)
    r = simulate_dribbling_planar(duration=0.01, sensor_fault=noisy)
    expected = BallObserver3D(finger=FingerParams(), params=with_wrench_noise(None, (0.5, 0.05))).pre_filter_hz
    assert expected < 0.5 * PRE_FILTER_MAX_HZ
    assert r.meta["observer_pre_filter_hz"] == pytest.approx(expected, rel=1e-12)
    quiet = simulate_dribbling_planar(duration=0.01, sensor_fault=SensorFaultParams(dropout=0.1, seed=1))
    assert quiet.meta["observer_pre_filter_hz"] == PRE_FILTER_MAX_HZ
