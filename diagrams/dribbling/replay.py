"""Standalone HTML replays (Meshcat ``StaticHtml``) of simulation results.

Meshcat starts a local web server (localhost only); the replay itself is a self-contained HTML
file that opens in any browser without the server.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import (
    Box,
    Meshcat,
    MeshcatAnimation,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from systems.common.models import add_model
from systems.dribbling.contact import FingerParams

if TYPE_CHECKING:
    from diagrams.dribbling.one_dof import DribblingResult


class ArmRunLogs(Protocol):
    """What ``dribbling_arm_replay`` reads from a 6-DoF run (``DribblingArmResult``,
    ``ElasticArmDribbleResult``): sample times ``t`` (N,), ``ball_position`` and
    ``ball_position_estimate`` (N, 3) [m], ``hand_pose`` (N, 12: position, then the rotation
    matrix column by column); an ``arm_q`` (N, n) and a ``ball_quaternion`` (N, 4) attribute are
    used when present."""

    t: np.ndarray
    ball_position: np.ndarray
    ball_position_estimate: np.ndarray
    hand_pose: np.ndarray


def dribbling_1dof_scene(meshcat: Meshcat, r_B: float, *, hand_width: float = 0.3) -> None:
    """The objects of a 1-DoF dribbling scene in ``meshcat``: the floor, the ball ``ball``
    (orange, radius ``r_B`` [m]), the observer's estimate ``observer`` (translucent blue) and the
    hand plate ``hand`` (grey, ``hand_width`` [m] square); place them with ``SetTransform`` at
    the ball's, the estimate's and the spring anchor's height + 5 mm."""
    meshcat.SetObject("floor", Box(1.0, 1.0, 0.01), Rgba(0.6, 0.6, 0.55, 1.0))
    meshcat.SetTransform("floor", RigidTransform([0.0, 0.0, -0.005]))
    meshcat.SetObject("ball", Sphere(r_B), Rgba(0.9, 0.45, 0.1, 1.0))
    meshcat.SetObject("observer", Sphere(r_B * 1.02), Rgba(0.2, 0.4, 0.9, 0.3))
    meshcat.SetObject("hand", Box(hand_width, hand_width, 0.01), Rgba(0.5, 0.5, 0.5, 0.8))


def dribbling_1dof_replay(result: DribblingResult, path: str | os.PathLike[str], *, fps: float = 60.0, hand_width: float = 0.3) -> Path:
    """Write an HTML replay of a ``DribblingResult``: the ball (orange), the observer's estimate
    (translucent blue), the hand plate at the spring anchor height (grey) and the floor."""
    r_B = result.metadata.get("ball", {}).get("r_B", 0.121)
    meshcat = Meshcat()
    meshcat.Delete()
    dribbling_1dof_scene(meshcat, r_B, hand_width=hand_width)
    anim = MeshcatAnimation(frames_per_second=fps)
    times = np.arange(result.t[0], result.t[-1], 1.0 / fps)
    for k, t in enumerate(times):
        i = min(np.searchsorted(result.t, t), result.t.size - 1)
        anim.SetTransform(k, "ball", RigidTransform([0.0, 0.0, result.z_ball[i]]))
        anim.SetTransform(k, "observer", RigidTransform([0.0, 0.0, result.z_hat[i]]))
        anim.SetTransform(k, "hand", RigidTransform([0.0, 0.0, result.z_hand[i] + 0.005]))
    meshcat.SetAnimation(anim)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path


def arm_replay_camera(result: ArmRunLogs, distance: float = 2.0,
                      direction: Sequence[float] = (1.0, 0.3, 0.45)) -> tuple[np.ndarray, np.ndarray]:
    """Default camera of ``dribbling_arm_replay``: ``(camera_in_world, target_in_world)`` [m].
    The target is the middle of the ball's and the hand's mean positions at the middle height
    of the ball's path (so the hand, the bouncing ball and the arm between the base and the
    hand are in view); the camera is ``distance`` away along ``direction`` (mostly along world
    x, i.e. facing the y-z plane of the planar motion, slightly from the side and above)."""
    hand = np.asarray(result.hand_pose)[:, :3]
    ball = np.asarray(result.ball_position)
    target = 0.5 * (np.mean(hand, axis=0) + np.mean(ball, axis=0))
    target[2] = 0.5 * (float(np.min(ball[:, 2])) + float(np.max(np.concatenate([ball[:, 2], hand[:, 2]]))))
    d = np.asarray(direction, float)
    return target + distance * d / np.linalg.norm(d), target


def dribbling_arm_scene(meshcat: Meshcat, r_B: float = 0.121, *, finger: FingerParams | None = None,
                        draw_fingers: bool = True) -> None:
    """The objects of a 6-DoF dribbling scene besides the arm: the floor, the ball ``ball`` (orange,
    with a stripe so its spin shows), the observer's estimate ``observer`` (translucent blue) and,
    with ``draw_fingers``, the finger plane ``fingers`` of ``finger`` (a ``FingerParams``; grey;
    place ``fingers`` at the hand pose {EE})."""
    fp = FingerParams() if finger is None else finger
    meshcat.SetObject("floor", Box(2.0, 2.0, 0.01), Rgba(0.6, 0.6, 0.55, 1.0))
    meshcat.SetTransform("floor", RigidTransform([0.0, 0.5, -0.005]))
    meshcat.SetObject("ball/sphere", Sphere(r_B), Rgba(0.9, 0.45, 0.1, 1.0))
    meshcat.SetObject("ball/stripe", Box(0.01, 2.02 * r_B, 0.02), Rgba(0.1, 0.1, 0.1, 1.0))
    meshcat.SetObject("observer", Sphere(r_B * 1.02), Rgba(0.2, 0.4, 0.9, 0.3))
    if draw_fingers:
        meshcat.SetObject("fingers/plane", Box(0.004, fp.width, fp.length), Rgba(0.5, 0.5, 0.5, 0.8))
        meshcat.SetTransform("fingers/plane", RigidTransform([fp.delta_x, 0.0, fp.delta_z + 0.5 * fp.length]))


def record_arm_motion(meshcat: Meshcat, model: str, q_frames: ArrayLike, fps: float,
                      add_bodies: Callable[[MultibodyPlant], object] | None = None) -> MeshcatAnimation:
    """The Meshcat animation of an arm (``urdf/<model>``, drawn by a MeshcatVisualizer in its
    illustration role) taking the joint positions ``q_frames[k]`` at frame k (``fps`` frames per
    second); ``add_bodies(plant)`` welds more bodies before the plant is finalised (the catching
    box). Further objects of the scene are animated on the returned animation."""
    b = DiagramBuilder()
    plant, sg = AddMultibodyPlantSceneGraph(b, 0.0)
    add_model(plant, model)
    if add_bodies is not None:
        add_bodies(plant)
    plant.Finalize()
    vis = MeshcatVisualizer.AddToBuilder(b, sg, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    anim = vis.StartRecording(set_transforms_while_recording=False)
    for k, q in enumerate(np.asarray(q_frames, float)):
        ctx.SetTime(k / fps)
        plant.SetPositions(pc, q)
        vis.ForcedPublish(vis.GetMyContextFromRoot(ctx))
    vis.StopRecording()
    return anim


def dribbling_arm_replay(result: ArmRunLogs, path: str | os.PathLike[str], *, fps: float = 60.0,
                         finger: FingerParams | None = None, r_B: float = 0.121, arm_model: str = "lwr3_7dof.urdf",
                         arm_q: ArrayLike | None = None, draw_fingers: bool = True) -> Path:
    """HTML replay of a 6-DoF dribbling run (``diagrams.dribbling.arm.DribblingArmResult``):
    the ball (orange, with a stripe so its spin shows), the observer's estimate (translucent
    blue), the finger plane (grey) from the logged hand pose, the floor and, for the full case
    (``result.arm_q``, or ``arm_q``: the elastic arm's ``result.q``), the arm drawn by a
    MeshcatVisualizer of ``urdf/<arm_model>``; ``draw_fingers=False`` leaves the finger plane out
    (the plate hand is part of its model's drawing). The default camera (``arm_replay_camera``) looks at the ball's and the hand's workspace from
    2 m."""
    fp = FingerParams() if finger is None else finger
    meshcat = Meshcat()
    meshcat.Delete()
    times = np.arange(result.t[0], result.t[-1], 1.0 / fps)
    idx = np.minimum(np.searchsorted(result.t, times), result.t.size - 1)
    anim = MeshcatAnimation(frames_per_second=fps)
    arm_q = getattr(result, "arm_q", None) if arm_q is None else np.asarray(arm_q)
    if arm_q is not None:
        anim = record_arm_motion(meshcat, arm_model, np.asarray(arm_q)[idx], fps)
    dribbling_arm_scene(meshcat, r_B, finger=fp, draw_fingers=draw_fingers)
    quaternions = getattr(result, "ball_quaternion", None)
    for k, i in enumerate(idx):
        q = quaternions[i] if quaternions is not None else [1, 0, 0, 0]
        R = RotationMatrix(Quaternion(np.asarray(q) / np.linalg.norm(q)))
        anim.SetTransform(k, "ball", RigidTransform(R, result.ball_position[i]))
        anim.SetTransform(k, "observer", RigidTransform(result.ball_position_estimate[i]))
        p, Rm = result.hand_pose[i, :3], result.hand_pose[i, 3:12].reshape(3, 3, order="F")
        anim.SetTransform(k, "fingers", RigidTransform(RotationMatrix(Rm), p))
    meshcat.SetAnimation(anim)
    camera, target = arm_replay_camera(result)
    meshcat.SetCameraPose(camera, target)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path
