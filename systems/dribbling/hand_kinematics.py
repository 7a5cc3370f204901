"""The measured hand frame {EE} of a MultibodyPlant arm in the project's pose layout.

The ball contact (``Ball6D``) and the ball observer (``BallObserver3D``) read the link-side
(measured) kinematics of the hand body: its pose as the 12-vector of ``systems.common.poses``
and its spatial velocity in Drake's order [w; v].
"""
from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import LeafSystem

from systems.common.poses import POSE_SIZE, pose_vector


class HandKinematics(LeafSystem):
    """Pose and spatial velocity of one plant body (the hand, {EE}) in {W}.

    .. pydrake_system::

        name: HandKinematics
        input_ports:
        - body_poses
        - body_spatial_velocities
        output_ports:
        - hand_pose
        - hand_spatial_velocity

    Inputs: the plant's ``body_poses`` and ``body_spatial_velocities`` output ports (abstract).
    Outputs: ``hand_pose`` (12): p_WE, R_WE column-major; ``hand_spatial_velocity`` (6):
    [omega_WE, v_WE] of the {EE} origin in {W}. {EE} is the body frame, or the frame at
    ``X_BodyEE`` (a ``RigidTransform`` in the body frame): X_WE = X_WB X_BE and
    v_E = v_B + omega x R_WB p_BE.
    """

    def __init__(self, plant, body, X_BodyEE=None):
        super().__init__()
        self._idx = int(body.index())
        self._X_BE = None if X_BodyEE is None else RigidTransform(X_BodyEE)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._vels = self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareVectorOutputPort("hand_pose", POSE_SIZE, self._calc_pose)
        self.DeclareVectorOutputPort("hand_spatial_velocity", 6, self._calc_vel)

    def _calc_pose(self, context, output):
        X = self._poses.Eval(context)[self._idx]
        if self._X_BE is not None:
            X = X.multiply(self._X_BE)
        output.SetFromVector(pose_vector(X.translation(), X.rotation().matrix()))

    def _calc_vel(self, context, output):
        V = self._vels.Eval(context)[self._idx]
        if self._X_BE is not None:
            R_WB = self._poses.Eval(context)[self._idx].rotation()
            V = V.Shift(R_WB.multiply(self._X_BE.translation()))
        output.SetFromVector(V.get_coeffs())
