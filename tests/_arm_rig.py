"""Shared test rig: the LWR elastic arm with the wrist sensor, a fixed applied spatial force on
the hand and fixed motor torques (no controller)."""
import numpy as np
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import DiagramBuilder

from systems.elastic.arm import ElasticJointArm, lwr_arm_params
from systems.sensing import ForceSensorParams, add_wrist_sensor

Q = np.array([0.3, 1.0, -0.2, 1.2, 0.4, 0.8, 0.1])


def build_rig(sensor_params=ForceSensorParams(), extra=None):
    b = DiagramBuilder()
    arm = ElasticJointArm(lwr_arm_params(), builder=b)
    sensor = add_wrist_sensor(b, arm.plant, params=sensor_params)
    b.ExportInput(arm.ports["motor_torque"], "u")
    b.ExportInput(arm.ports["external_spatial_force"], "f")
    parts = dict(arm=arm, sensor=sensor)
    if extra is not None:
        parts.update(extra(b, arm, sensor))
    return b.Build(), parts


def hand_force(plant, F_W, M_W=(0.0, 0.0, 0.0), p_B=(0.0, 0.0, 0.0)):
    F = ExternallyAppliedSpatialForce()
    F.body_index = plant.GetBodyByName("hand").index()
    F.p_BoBq_B = np.asarray(p_B, float)
    F.F_Bq_W = SpatialForce(np.asarray(M_W, float), np.asarray(F_W, float))
    return F


def newton_euler_reading(plant, pc, F_W, M_W=(0.0, 0.0, 0.0), p_B=(0.0, 0.0, 0.0)):
    """Hand-on-flange wrench [f; m] about the hand origin in the hand frame, from Newton-Euler with
    the plant's accelerations and a spatial force (M_W, F_W) applied at p_B on the hand."""
    hand = plant.GetBodyByName("hand")
    X = plant.EvalBodyPoseInWorld(pc, hand)
    R = X.rotation().matrix()
    w = plant.EvalBodySpatialVelocityInWorld(pc, hand).rotational()
    A = plant.EvalBodySpatialAccelerationInWorld(pc, hand)
    Mi = hand.CalcSpatialInertiaInBodyFrame(pc)
    m, c = Mi.get_mass(), R @ Mi.get_com()
    Ic = R @ Mi.Shift(Mi.get_com()).CalcRotationalInertia().CopyToFullMatrix3() @ R.T
    al = A.rotational()
    a_c = A.translational() + np.cross(al, c) + np.cross(w, np.cross(w, c))
    g = plant.gravity_field().gravity_vector()
    F_W, M_W = np.asarray(F_W, float), np.asarray(M_W, float)
    r_q = R @ np.asarray(p_B, float)
    M_ext_O = M_W + np.cross(r_q, F_W)
    f = F_W + m * (g - a_c)
    mo = M_ext_O + np.cross(c, m * (g - a_c)) - (Ic @ al + np.cross(w, Ic @ w))
    return np.concatenate([R.T @ f, R.T @ mo])


def hand_parts():
    """The URDF generator's hand parts (name, mass, centre, ...), independent of the parsed model."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "urdf" / "make_lwr3_7dof.py"
    spec = importlib.util.spec_from_file_location("make_lwr3_7dof", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.HAND_PARTS


def hand_mass():
    return sum(part[1] for part in hand_parts())


def hand_com():
    parts = hand_parts()
    return sum(part[1] * np.array(part[2]) for part in parts) / hand_mass()
