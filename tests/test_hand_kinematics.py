"""HandKinematics: the hand frame from a private plant context equals the plant's own body
pose and velocity outputs (two routes), with and without a frame offset X_BodyEE."""
import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from systems.common.poses import pose_from_vector
from systems.dribbling.hand_kinematics import HandKinematics
from systems.elastic.arm import ElasticJointArm, lwr_arm_params


@pytest.mark.parametrize("offset", [False, True])
def test_hand_kinematics_equals_plant_outputs(offset):
    b = DiagramBuilder()
    arm = ElasticJointArm(lwr_arm_params(), builder=b)
    plant = arm.plant
    hand = plant.GetBodyByName("hand")
    X_BE = RigidTransform(RollPitchYaw(0.3, -0.2, 0.7), [0.05, -0.02, 0.1]) if offset else None
    kin = b.AddSystem(HandKinematics(plant, hand, X_BodyEE=X_BE))
    b.Connect(plant.get_state_output_port(), kin.GetInputPort("plant_state"))
    d = b.Build()
    ctx = d.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    kc = kin.GetMyContextFromRoot(ctx)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, v = rng.uniform(-1.5, 1.5, 7), rng.normal(size=7)
        plant.SetPositionsAndVelocities(pc, np.concatenate([q, v]))
        X_WB = plant.get_body_poses_output_port().Eval(pc)[hand.index()]
        V_WB = plant.get_body_spatial_velocities_output_port().Eval(pc)[hand.index()]
        X_WE = X_WB if X_BE is None else X_WB.multiply(X_BE)
        p_off = np.zeros(3) if X_BE is None else X_WB.rotation().multiply(X_BE.translation())
        w, v_B = V_WB.rotational(), V_WB.translational()
        p, R = pose_from_vector(kin.GetOutputPort("hand_pose").Eval(kc))
        assert np.allclose(p, X_WE.translation(), atol=1e-14)
        assert np.allclose(R, X_WE.rotation().matrix(), atol=1e-14)
        twist = kin.GetOutputPort("hand_spatial_velocity").Eval(kc)
        assert np.allclose(twist, np.concatenate([w, v_B + np.cross(w, p_off)]), atol=1e-13)
