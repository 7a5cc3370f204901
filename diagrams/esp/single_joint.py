"""Single elastic joint examples of Sec. III of Keppler et al. (T-RO 2018): regulation
(11)-(17) and tracking (29)-(36) with ESP, and feedback-linearisation FSF (24)-(28), on the
gravity-free one-joint model ``urdf/single_elastic_joint.urdf`` (M = 0.1 kg m^2) with a linear
spring K and motor inertia B.

ESP here is the general ``EspController`` with constant damping D = 2 xi_1 sqrt(M K),
K_D = 2 xi_2 sqrt(B K) (xi = 0.7, the gain analysis' choice); for one gravity-free joint it
reduces to (12)+(15) (regulation) and (31)+(34) (tracking).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.common.simulation import make_simulator
from systems.elastic.arm import ArmParams, ElasticJointArm
from systems.elastic.baselines import FeedbackLinearizationFSF
from systems.elastic.esp import ConstantDamping, EspController
from systems.elastic.gains import B_DEFAULT, K_P_DEFAULT, XI
from systems.elastic.springs import LinearSpring
from systems.elastic.trajectory import ConstantTrajectory, DesiredTrajectorySource, Trajectory

M_JOINT = 0.1  # link inertia of urdf/single_elastic_joint.urdf


def single_joint_params(K: float = 200.0, B: float = B_DEFAULT) -> ArmParams:
    return ArmParams(springs=(LinearSpring(K),), B=(B,), model="single_elastic_joint.urdf", name="joint")


@dataclass
class SingleJointResult:
    """Logs: ``t``, ``q``, ``qdot``, ``theta``, ``thetadot``, ``q_desired``; ``V`` is the
    Lyapunov function of footnote 5 (regulation, ESP) or NaN."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    theta: np.ndarray
    thetadot: np.ndarray
    q_desired: np.ndarray
    V: np.ndarray
    gains: dict[str, float]


def simulate_single_joint(*, controller: str = "esp", K: float = 200.0, B: float = B_DEFAULT,
                          K_P: float = K_P_DEFAULT, trajectory: Trajectory | None = None,
                          x0: Sequence[float] = (0.2, 0.0, 0.2, 0.0),
                          duration: float = 2.0, period: float = 1e-3, xi: float = XI) -> SingleJointResult:
    """Simulate the single joint under ESP ("esp") or feedback linearisation ("fl", regulation
    to 0 with the gains matched at M_ref, K_ref). ``x0`` = (q, qdot, theta, thetadot)."""
    params = single_joint_params(K, B)
    builder = DiagramBuilder()
    arm = ElasticJointArm(params, builder=builder)
    D, KD = 2 * xi * np.sqrt(M_JOINT * K), 2 * xi * np.sqrt(B * K)
    trajectory = trajectory or ConstantTrajectory([0.0])
    if controller == "esp":
        ctrl = builder.AddSystem(EspController(arm, "esp", K_P=K_P, damping=ConstantDamping(D=D, K_D=KD),
                                               period=period))
        src = builder.AddSystem(DesiredTrajectorySource(trajectory))
        builder.Connect(src.get_output_port(), ctrl.GetInputPort("desired_trajectory"))
    elif controller == "fl":
        ctrl = builder.AddSystem(FeedbackLinearizationFSF(arm, period=period))
        src = builder.AddSystem(DesiredTrajectorySource(ConstantTrajectory([0.0])))
    else:
        raise ValueError(f"controller = {controller!r} is not one of ('esp', 'fl')")
    builder.Connect(arm.ports["link_state"], ctrl.GetInputPort("link_state"))
    builder.Connect(arm.ports["motor_state"], ctrl.GetInputPort("motor_state"))
    builder.Connect(ctrl.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    logs = [LogVectorOutput(arm.ports[k], builder, 1e-3) for k in ("link_state", "motor_state")]
    logd = LogVectorOutput(src.get_output_port(), builder, 1e-3)
    diagram = builder.Build()
    sim = make_simulator(diagram, accuracy=1e-9, integration_scheme="runge_kutta5", max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    arm.set_state(ctx, [x0[0]], [x0[1]], [x0[2]], [x0[3]])
    sim.AdvanceTo(duration)
    L, Mo, Ld = (lg.FindLog(ctx) for lg in (*logs, logd))
    t = L.sample_times()
    q, qd = L.data()
    th, thd = Mo.data()
    V = np.full(t.size, np.nan)
    if controller == "esp" and isinstance(trajectory, ConstantTrajectory):
        qdd = K * (th - q) / M_JOINT
        eta = th + D * qd / K - trajectory.q[0]           # (11) with eta_d = q_d
        etad = thd + D * qdd / K
        V = 0.5 * (M_JOINT * qd**2 + B * etad**2 + K * (eta + trajectory.q[0] - q) ** 2 + K_P * eta**2)
    return SingleJointResult(t=t, q=q, qdot=qd, theta=th, thetadot=thd, q_desired=Ld.data()[0], V=V,
                             gains=dict(D=D, K_D=KD, K_P=K_P, K=K, B=B, M=M_JOINT))
