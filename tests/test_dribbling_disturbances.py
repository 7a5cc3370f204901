"""Disturbances of the true ball in the dribbling loops: a horizontal push and a floor COR error
(``ball_push``, ``ball_cor_error`` of ``simulate_dribbling_arm`` and ``ElasticArmDribbleParams``)."""
import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.dribbling.arm import DribbleArmScenario, simulate_dribbling_arm
from diagrams.dribbling.elastic_arm import ElasticArmDribbleParams
from systems.dribbling.ball6d import Ball6D, Ball6DParams
from systems.dribbling.contact import (
    COR_REFERENCE_SPEED,
    ContactParams,
    HuntCrossleyParams,
    floor_restitution,
    floor_with_cor_error,
    hunt_crossley_restitution,
)


def _drop_restitution(floor: HuntCrossleyParams, v: float) -> float:
    """Rebound speed / impact speed of a ``Ball6D`` dropped straight on ``floor`` at ``v`` (the
    hand far away), measured at the height r_B from the simulated state after the contact."""
    p = Ball6DParams()
    ball = Ball6D(p, dataclasses.replace(ContactParams(), floor=floor))
    ctx = ball.CreateDefaultContext()
    ball.GetInputPort("hand_pose").FixValue(ctx, np.r_[0.0, 0.0, 10.0, np.eye(3).ravel()])
    ball.GetInputPort("hand_spatial_velocity").FixValue(ctx, np.zeros(6))
    ball.set_ball_state(ctx, [0.0, 0.0, p.r_B + 1e-9], velocity=[0.0, 0.0, -v])
    sim = Simulator(ball, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-9)
    sim.AdvanceTo(0.03)                       # the contact lasts ~13 ms
    x = ctx.get_continuous_state_vector().CopyToVector()
    assert x[2] > p.r_B and x[9] > 0          # in flight, rising
    return float(np.sqrt(x[9] ** 2 + 2 * p.g * (x[2] - p.r_B)) / v)


def test_floor_restitution_is_the_simulated_one_and_the_error_scales_it():
    """Two routes: the 1-D integral of ``floor_restitution`` against the simulated ``Ball6D``;
    ``floor_with_cor_error`` scales the simulated restitution by exactly (1 + error) at 4 m/s
    (the first-order 1 - 2 D v / (3 K) would give 0.925 instead of 0.9 for -10 %)."""
    floor = HuntCrossleyParams()
    v = COR_REFERENCE_SPEED
    e0 = _drop_restitution(floor, v)
    assert e0 == pytest.approx(floor_restitution(v, floor), abs=2e-6)
    assert abs(e0 - hunt_crossley_restitution(v, floor)) > 5e-3     # the first-order form is not it
    for error in (-0.1, 0.05):
        e1 = _drop_restitution(floor_with_cor_error(floor, error), v)
        assert e1 / e0 == pytest.approx(1.0 + error, abs=2e-6)
    assert floor_with_cor_error(floor, 0.0) is floor


def test_bad_disturbances_are_refused_naming_the_field():
    for kwargs, field in ((dict(ball_push=(1.0, 0.5)), "ball_push"), (dict(ball_push=(-1.0, 0.1, 0.0)), "ball_push"),
                          (dict(ball_push=(1.0, np.nan, 0.0)), "ball_push"), (dict(ball_cor_error=0.2), "ball_cor_error"),
                          (dict(ball_cor_error=-1.0), "ball_cor_error"), (dict(ball_cor_error="x"), "ball_cor_error")):
        with pytest.raises(ValueError, match=field):
            simulate_dribbling_arm(duration=1.0, **kwargs)
        with pytest.raises(ValueError, match=f"DribbleArmScenario.{field}"):
            DribbleArmScenario(**kwargs)
        with pytest.raises(ValueError, match=f"ElasticArmDribbleParams.{field}"):
            ElasticArmDribbleParams(**kwargs)


def test_lwr_push_and_cor_error_reach_the_true_ball():
    """1.3 s of the LWR loop with ball_cor_error -10 % and a push (0.2, -0.1) m/s at 1.2 s (the
    ball in flight): the ball's horizontal velocity jumps by exactly the push between the 1 ms
    samples around 1.2 s (nothing else acts horizontally in flight), and every floor bounce has
    the restitution of the erroneous floor at its impact speed (``floor_restitution``), not the
    nominal one."""
    err, push = -0.1, (1.2, 0.2, -0.1)
    r = simulate_dribbling_arm(duration=1.3, ball_push=push, ball_cor_error=err)
    assert not r.ball_lost and r.meta["ball_push"] == push and r.meta["ball_cor_error"] == err
    i = int(np.searchsorted(r.t, push[0] - 1e-9))            # the sample at t (logged before the push)
    assert r.t[i] == pytest.approx(push[0]) and not r.contact_flags[i - 1:i + 2].any()
    np.testing.assert_allclose(r.ball_velocity[i + 1, :2] - r.ball_velocity[i, :2], push[1:], atol=1e-9)
    np.testing.assert_allclose(r.ball_velocity[i, :2] - r.ball_velocity[i - 1, :2], 0.0, atol=1e-9)
    b, floor = Ball6DParams(), ContactParams().floor
    bad = floor_with_cor_error(floor, err, m_B=b.m_B, g=b.g)
    on = r.contact_flags[:, 0] > 0.5
    starts = np.where(np.diff(on.astype(int)) > 0)[0]        # last flight sample before each floor contact
    ends = np.where(np.diff(on.astype(int)) < 0)[0] + 1      # first flight sample after it
    assert starts.size >= 2
    for a, e in zip(starts, ends):
        z, vz = r.ball_position[[a, e], 2], r.ball_velocity[[a, e], 2]
        speed = np.sqrt(vz ** 2 + 2 * b.g * (z - b.r_B))     # at the height r_B, in flight
        measured = speed[1] / speed[0]
        assert measured == pytest.approx(floor_restitution(speed[0], bad, b.m_B, b.g), abs=2e-3)
        assert measured < floor_restitution(speed[0], floor, b.m_B, b.g) - 0.05

