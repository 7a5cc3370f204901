"""The online stiffness choice (issue 10, item 5): the golden-section search on the 1-DoF peak
power curve (whose minimum is known) and the Drake system's VSA rate and cycle bookkeeping."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from systems.common.simulation import make_simulator
from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle import peak_power_curve
from systems.elastic.stiffness_adaptation import GoldenSectionSearch, StiffnessAdaptation


def K_of_sigma(s):
    return 60.0 + 50.0 * np.asarray(s)       # a stiffness setting mapped to K_H [N/m]


def test_golden_section_finds_the_minimum_of_the_1dof_peak_power_curve():
    grid = np.linspace(0.0, 10.0, 41)
    curve = peak_power_curve(K_of_sigma(grid), route="simulation", ball=BallParams())
    best = grid[np.nanargmin(curve["P_max"])]
    search = GoldenSectionSearch(0.0, 10.0, tol=0.5)
    evaluations = 0
    while not search.done:
        s = search.propose()
        search.report(float(peak_power_curve([K_of_sigma(s)], route="simulation")["P_max"][0]))
        evaluations += 1
    assert abs(search.propose() - best) <= 0.5 + (grid[1] - grid[0])
    assert evaluations <= 10
    restored = GoldenSectionSearch.from_state(search.state, 0.5)
    assert restored.done and restored.propose() == search.propose()
    with pytest.raises(ValueError, match="interval"):
        GoldenSectionSearch(3.0, 3.0, 0.5)


class _PowerOfSigma(LeafSystem):
    """Test rig: u = [P(sigma), 0...], thetadot = [1, 0...] so that sum u thetadot = P(sigma)."""

    def __init__(self, f):
        super().__init__()
        self.f = f
        self._s = self.DeclareVectorInputPort("sigma", 1)
        self.DeclareVectorOutputPort("u", 2, lambda c, o: o.SetFromVector([self.f(self._s.Eval(c)[0]), 0.0]))
        self.DeclareVectorOutputPort("m", 4, lambda c, o: o.SetFromVector([0.0, 0.0, 1.0, 0.0]))


def test_adaptation_system_moves_at_the_vsa_rate_and_settles_at_the_minimum():
    f = lambda s: (s - 6.3) ** 2 + 5.0      # noqa: E731  (a known minimum at 6.3 deg)
    b = DiagramBuilder()
    ad = b.AddSystem(StiffnessAdaptation(2, 0.0, 0.0, 10.0, cycle=0.1, rate=20.0, settle=1, measure=1, tol=0.3))
    rig = b.AddSystem(_PowerOfSigma(f))
    b.Connect(ad.GetOutputPort("stiffness_setting"), rig.GetInputPort("sigma"))
    b.Connect(rig.GetOutputPort("u"), ad.GetInputPort("motor_torque"))
    b.Connect(rig.GetOutputPort("m"), ad.GetInputPort("motor_state"))
    sim = make_simulator(b.Build())
    ctx = ad.GetMyContextFromRoot(sim.get_context())
    sim.AdvanceTo(0.05)
    # first target c = 10 - 0.618 * 10 = 3.82: after 50 ms at 20 deg/s the VSA is at 1.0 deg
    assert ad.GetOutputPort("stiffness_setting").Eval(ctx)[0] == pytest.approx(1.0, abs=0.021)
    sim.AdvanceTo(5.0)
    st = ad.GetOutputPort("adaptation_state").Eval(ctx)
    assert st[3] == 1.0                                  # done
    assert abs(ad.GetOutputPort("stiffness_setting").Eval(ctx)[0] - 6.3) < 0.3


def test_variable_springs_follow_the_setting_in_the_transmission_and_in_esp():
    """With ``spring_family`` the transmission's torque is psi(phi; sigma) at the input sigma,
    and ESP+ with ``stiffness_input`` uses the same springs as a controller built at that sigma."""
    from pydrake.systems.primitives import ConstantVectorSource

    from systems.elastic.arm import ElasticJointArm, ElasticTransmission, hasy_arm_params, hasy_springs
    from systems.elastic.esp import PAPER_K_P, EspController
    from systems.elastic.springs import SpringSet

    phi = np.array([0.05, -0.1, 0.2, 0.02, -0.3])
    for sigma in (0.0, 4.0, 10.0):
        b = DiagramBuilder()
        tr = b.AddSystem(ElasticTransmission(hasy_arm_params(), spring_family=hasy_springs))
        b.Connect(b.AddSystem(ConstantVectorSource([sigma])).get_output_port(), tr.GetInputPort("stiffness_setting"))
        b.Connect(b.AddSystem(ConstantVectorSource(np.zeros(5))).get_output_port(), tr.GetInputPort("motor_torque"))
        b.Connect(b.AddSystem(ConstantVectorSource(np.zeros(10))).get_output_port(), tr.GetInputPort("link_state"))
        d = b.Build()
        ctx = d.CreateDefaultContext()
        tctx = tr.GetMyMutableContextFromRoot(ctx)
        tctx.SetContinuousState(np.concatenate([phi, np.zeros(5)]))
        np.testing.assert_allclose(tr.GetOutputPort("joint_torque").Eval(tctx), SpringSet(hasy_springs(sigma)).torque(phi),
                                   rtol=1e-14)
    arm_var = ElasticJointArm(hasy_arm_params(), spring_family=hasy_springs)
    esp_var = EspController(arm_var, "esp+", K_P=PAPER_K_P, derivatives="stencil", stiffness_input=True)
    esp_fix = EspController(ElasticJointArm(hasy_arm_params(sigma_deg=7.0)), "esp+", K_P=PAPER_K_P, derivatives="stencil")
    q = np.array([0.1, 0.5, 0.0, 1.2, 0.0])
    des = np.zeros((5, 5))
    des[0] = q + 0.01
    args = (q, np.full(5, 0.1), q + 0.05, np.zeros(5), des)
    u_fix = esp_fix.compute(*args).u
    np.testing.assert_allclose(esp_var.compute(*args, sigma=7.0).u, u_fix, rtol=1e-12, atol=1e-10)
    # the system reads the setting from its input: its first tick at sigma = 7 applies the same law
    ctx = esp_var.CreateDefaultContext()
    for port, value in (("link_state", np.concatenate(args[:2])), ("motor_state", np.concatenate(args[2:4])),
                        ("desired_trajectory", des.ravel()), ("stiffness_setting", [7.0])):
        esp_var.GetInputPort(port).FixValue(ctx, value)
    u_tick = esp_var.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector()
    np.testing.assert_allclose(u_tick, u_fix, rtol=1e-12, atol=1e-10)
    with pytest.raises(ValueError, match="sigma"):
        esp_var.compute(*args)            # the setting is an explicit argument: no hidden default
    with pytest.raises(ValueError, match="spring_family"):
        esp_fix.compute(*args, sigma=7.0)
    with pytest.raises(ValueError, match="spring_family"):
        EspController(ElasticJointArm(hasy_arm_params()), "esp+", K_P=PAPER_K_P, stiffness_input=True)
