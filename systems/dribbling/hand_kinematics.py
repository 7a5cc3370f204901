"""The measured hand frame {EE} of a MultibodyPlant arm in the project's pose layout.

The ball contact (``Ball6D`` / ``ArmBall6D``) and the ball observer (``BallObserver3D``) read the
link-side (measured) kinematics of the hand body: its pose as the 12-vector of
``systems.common.poses`` and its spatial velocity in Drake's order [w; v].

Speed: the contact force is evaluated at every integrator stage, so the hand kinematics are
too. ``BodyFrameKinematics`` computes them from the plant's state vector in a private plant
context (one ``SetPositionsAndVelocities`` and two kinematics evaluations, about 6 us) instead
of from the plant's ``body_poses`` / ``body_spatial_velocities`` ports, whose lists of every
body cost about 4 us each to hand to Python. ``ArmBall6D`` calls it inside its contact cache;
the ``HandKinematics`` system wraps it for the 1 kHz readers (observer, logs) in one cache
entry that depends on the state alone.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import LeafSystem, ValueProducer

from systems.common.poses import POSE_SIZE


class BodyFrameKinematics:
    """Pose and spatial velocity in {W} of the frame {EE} fixed on ``body`` of ``plant`` (at
    ``X_BodyEE`` in the body frame; the body frame itself by default), from the plant's state.

    ``kin(plant_state)`` returns ``(pose, twist)`` as lists of floats: the 12 pose values
    (p_WE, R_WE column-major) and [omega_WE, v_WE] of the {EE} origin, with X_WE = X_WB X_BE and
    v_E = v_B + omega x R_WB p_BE. Attributes: ``plant``, ``body``, ``X_BodyEE``
    (``RigidTransform``), ``num_states`` (the size of the plant's state).

    Its private plant context is scratch space shared by every caller and context: each call sets
    all of its positions and velocities (``SetPositionsAndVelocities``) before reading poses and
    velocities, which depend on nothing else, so no result depends on the order of calls."""

    def __init__(self, plant: MultibodyPlant, body: RigidBody, X_BodyEE: RigidTransform | None = None) -> None:
        self.plant, self.body = plant, body
        self.X_BodyEE = RigidTransform() if X_BodyEE is None else RigidTransform(X_BodyEE)
        self._offset = not self.X_BodyEE.IsExactlyIdentity()
        self._p_BE = tuple(self.X_BodyEE.translation().tolist())
        self.num_states = plant.num_multibody_states()
        self._ctx = plant.CreateDefaultContext()

    def __call__(self, plant_state: ArrayLike) -> tuple[list[float], list[float]]:
        plant, ctx = self.plant, self._ctx
        plant.SetPositionsAndVelocities(ctx, plant_state)
        X = plant.EvalBodyPoseInWorld(ctx, self.body)
        twist = plant.EvalBodySpatialVelocityInWorld(ctx, self.body).get_coeffs().tolist()
        if not self._offset:
            m = X.GetAsMatrix34().ravel(order="F").tolist()     # [R[:, 0], R[:, 1], R[:, 2], p]
            return m[9:] + m[:9], twist
        # v_E = v_B + omega x (R_WB p_BE) in plain floats (RotationMatrix.multiply of a vector
        # costs a Python shape wrapper, several us, at every integrator stage)
        r00, r10, r20, r01, r11, r21, r02, r12, r22 = X.GetAsMatrix34()[:, :3].ravel(order="F").tolist()
        px, py, pz = self._p_BE
        ox = r00 * px + r01 * py + r02 * pz
        oy = r10 * px + r11 * py + r12 * pz
        oz = r20 * px + r21 * py + r22 * pz
        wx, wy, wz, vx, vy, vz = twist
        m = X.multiply(self.X_BodyEE).GetAsMatrix34().ravel(order="F").tolist()
        return m[9:] + m[:9], [wx, wy, wz, vx + (wy * oz - wz * oy), vy + (wz * ox - wx * oz), vz + (wx * oy - wy * ox)]


class HandKinematics(LeafSystem):
    """Pose and spatial velocity of one plant body (the hand, {EE}) in {W}.

    .. pydrake_system::

        name: HandKinematics
        input_ports:
        - plant_state
        output_ports:
        - hand_pose
        - hand_spatial_velocity

    Input: ``plant_state`` (the plant's ``get_state_output_port()``, [q; v] of every model
    instance). Outputs: ``hand_pose`` (12): p_WE, R_WE column-major; ``hand_spatial_velocity``
    (6): [omega_WE, v_WE] of the {EE} origin in {W}. {EE} is the body frame, or the frame at
    ``X_BodyEE`` (a ``RigidTransform`` in the body frame); see ``BodyFrameKinematics``.
    """

    def __init__(self, plant: MultibodyPlant, body: RigidBody, X_BodyEE: RigidTransform | None = None) -> None:
        super().__init__()
        self.kinematics = BodyFrameKinematics(plant, body, X_BodyEE)
        self._state = self.DeclareVectorInputPort("plant_state", self.kinematics.num_states)
        self._cache = self.DeclareCacheEntry(
            "hand_kinematics", ValueProducer(allocate=AbstractValue.Make((np.zeros(POSE_SIZE), np.zeros(6))).Clone,
                                             calc=self._calc_kinematics), {self._state.ticket()})
        deps = {self._cache.ticket()}
        self.DeclareVectorOutputPort("hand_pose", POSE_SIZE,
                                     lambda c, o: o.SetFromVector(self._cache.Eval(c)[0]), prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("hand_spatial_velocity", 6,
                                     lambda c, o: o.SetFromVector(self._cache.Eval(c)[1]), prerequisites_of_calc=deps)

    def _calc_kinematics(self, context, value):
        pose, twist = self.kinematics(self._state.Eval(context))
        value.set_value((np.array(pose), np.array(twist)))
