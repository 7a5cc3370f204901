"""ESP+'s sensitivity to the estimated external torque and the noise budget of its tau_ext
(systems.elastic.torque_filter): the gain du/dtau_ext against its closed form, the noise chain's
variance against a Monte-Carlo run, the filter's step response, the poles' budget, and the
elastic dribbling diagram building the filter only where noise is stated."""
import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.elastic.arm import ArmParams, ElasticJointArm
from systems.elastic.esp import ConstantDamping, EspController
from systems.elastic.springs import LinearSpring
from systems.elastic.torque_filter import (
    ExternalTorqueFilter,
    filtered_variance_gain,
    momentum_residual_impulse,
    noise_budget_poles,
    pole_corner,
)
from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator

M_ROD = 0.1   # urdf/single_elastic_joint.urdf, no gravity about its vertical axis


def _one_joint_esp(variant):
    arm = ElasticJointArm(ArmParams(springs=(LinearSpring(200.0),), B=(0.5,), model="single_elastic_joint.urdf",
                                    name="joint"))
    return EspController(arm, variant, K_P=30.0, damping=ConstantDamping(D=2.0, K_D=5.0), period=0.0,
                         external_torque_input=True)


@pytest.mark.parametrize("variant", ["esp", "esp+"])
def test_external_torque_gain_is_the_closed_form_of_fig9(variant):
    """Linear spring K, constant D, K_D, one joint without gravity: tau_ext enters only through
    qddot = (K phi + tau_ext) / M into ndot = M q_d''' - D (qddot - qddot_d), so etadot = thetadot -
    qdot_d - ndot / K carries + D / (K M) tau_ext and u = ... - K_D etadot gives du/dtau_ext =
    -K_D D / (K M) = -5 * 2 / (200 * 0.1) = -0.5, whatever the state (nddot has no qddot here)."""
    esp = _one_joint_esp(variant)
    des = np.array([[0.2], [0.5], [-1.0], [3.0], [10.0]])
    for q, qd, th, thd in ((0.1, 0.3, 0.15, 0.2), (-0.4, -2.0, -0.3, 1.0)):
        G = esp.external_torque_gain([q], [qd], [th], [thd], des, tau_ext=np.array([0.7]))
        assert G.shape == (1, 1)
        assert G[0, 0] == pytest.approx(-5.0 * 2.0 / (200.0 * M_ROD), rel=1e-9)


def test_residual_impulse_matches_the_estimator_noise_gain():
    """Two routes to the observer's noise variance gain: the squared sum of the trapezoidal
    recursion's impulse response and the estimator's closed form c / (1 + c)."""
    for k_O in (50.0, 200.0, 800.0):
        est = JointTorqueWrenchEstimator(k_O, model="hasy_arm_5dof.urdf")
        imp = momentum_residual_impulse(k_O, 1e-3)
        assert filtered_variance_gain(imp, 0.0) == pytest.approx(float(est.residual_noise_gain()[0]), rel=1e-9)


@pytest.mark.parametrize("a", [0.0, 0.9, 0.99562])
def test_filtered_variance_gain_against_monte_carlo(a):
    """White noise through the observer's recursion r_{k+1} (1 + c) = r_k (1 - c) - c (n_k + n_{k+1})
    and the filter y_k = a y_{k-1} + (1 - a) r_k, simulated: its variance within 3 % of the
    predicted gain (4e5 samples)."""
    k_O, h = 200.0, 1e-3
    c = 0.5 * k_O * h
    rng = np.random.default_rng(1)
    n = rng.standard_normal(400_000)
    r = np.zeros_like(n)
    for k in range(n.size - 1):       # plain recursion (vectorising it would be the same formula)
        r[k + 1] = (r[k] * (1 - c) - c * (n[k] + n[k + 1])) / (1 + c)
    y = np.zeros_like(r)
    for k in range(1, r.size):
        y[k] = a * y[k - 1] + (1 - a) * r[k]
    measured = float(np.var(y[5000:]))
    assert measured == pytest.approx(filtered_variance_gain(momentum_residual_impulse(k_O, h), a), rel=0.03)


def test_filter_step_response_and_pass_through():
    """A unit step from zero: channel k reads 1 - a_k^(j+1) at the j-th tick; a = 0 passes the
    input itself (bitwise); the value is the filter's state after each update."""
    a = np.array([0.0, 0.5, 0.99])
    filt = ExternalTorqueFilter(a, 1e-3)
    sim = Simulator(filt)
    ctx = sim.get_mutable_context()
    step = np.array([0.123456789, 1.0, 1.0])
    filt.get_input_port().FixValue(ctx, step)
    out = filt.get_output_port()
    v0 = out.Eval(ctx)
    assert v0[0] == step[0] and v0[1:] == pytest.approx([0.5, 0.01], rel=1e-12)
    for j in range(1, 6):
        sim.AdvanceTo(j * 1e-3 - 1e-6)    # after the update at (j - 1) ms, before the next
        expected = 1.0 - a[1:] ** (j + 1)
        v = out.Eval(ctx)
        assert v[0] == step[0]
        assert v[1:] == pytest.approx(expected, rel=1e-12)


def test_noise_budget_poles_meet_the_budget_exactly_where_they_filter():
    """For the filtered channels the worst motor-torque noise is the budget (the least lag that
    meets it); unfiltered channels are within it; no noise, no filter; an infinite limit needs none."""
    G = np.array([[-6.2, 0.0, -0.1], [1.7, -14.4, -2.9], [0.0, -0.8, -86.3]])
    L = np.array([65.0, 65.0, 4.0])
    sigma, k_O, h, beta = 0.05, 200.0, 1e-3, 0.05
    a = noise_budget_poles(G, sigma, L, k_O=k_O, period=h, budget=beta)
    imp = momentum_residual_impulse(k_O, h)
    for k in range(3):
        worst = float(np.max(np.abs(G[:, k]) / L)) * sigma * np.sqrt(filtered_variance_gain(imp, a[k]))
        if a[k] > 0:
            assert worst == pytest.approx(beta, rel=1e-6)
        else:
            assert worst <= beta
    assert a[0] == a[1] == 0.0 and a[2] > 0.99
    assert 3.0 < pole_corner(a, h)[2] < 6.0          # 4.4 rad/s
    assert np.all(noise_budget_poles(G, 0.0, L, k_O=k_O, period=h) == 0.0)
    assert np.all(noise_budget_poles(G, sigma, np.full(3, np.inf), k_O=k_O, period=h) == 0.0)


@pytest.mark.parametrize("kw, match", [
    (dict(noise_std=-0.1), "noise_std"), (dict(torque_limits=[65.0, -1.0, 4.0]), "torque_limits"),
    (dict(budget=0.0), "budget"), (dict(k_O=0.0), "k_O"),
])
def test_noise_budget_bad_input(kw, match):
    args = dict(gain=np.eye(3), noise_std=0.05, torque_limits=[65.0, 65.0, 4.0], k_O=200.0, period=1e-3)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        noise_budget_poles(**args)
    with pytest.raises(ValueError, match="poles"):
        ExternalTorqueFilter([0.5, 1.0])


def test_elastic_dribbling_filters_only_where_noise_is_stated():
    """The campaign's elastic loop: without stated noise no filter is built (the nominal run is
    unchanged); with 0.05 Nm per joint only the forearm rotation (joint 5, 4 Nm motor, du5/dtau5
    = -86 Nm/Nm) is filtered, at a corner of 4.4 rad/s; twice the noise lowers the corner."""
    from diagrams.dribbling.elastic_arm import DribbleElasticArmScenario, build_elastic_arm_dribbling

    s = DribbleElasticArmScenario()
    corners = {}
    for noise in (0.0, 0.05, 0.1):
        params = dataclasses.replace(s.params, joint_torque_noise=noise)
        b = build_elastic_arm_dribbling(duration=0.5, sigma_deg=s.sigma_deg, hand=s.hand, params=params,
                                        torque_check=0.1)
        names = {b.diagram.GetSystems()[i].get_name() for i in range(len(b.diagram.GetSystems()))}
        assert ("external_torque_filter" in names) == (noise > 0)
        corners[noise] = pole_corner(b.external_torque_poles, 1e-3)
    assert np.all(np.isinf(corners[0.0]))
    assert np.all(np.isinf(corners[0.05][:4])) and 3.5 < corners[0.05][4] < 5.5
    assert corners[0.1][4] < corners[0.05][4] / 2
