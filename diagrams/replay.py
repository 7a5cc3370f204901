"""Standalone HTML replays (Meshcat ``StaticHtml``) of simulation results.

Meshcat starts a local web server (localhost only); the replay itself is a self-contained HTML
file that opens in any browser without the server.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def dribbling_1dof_replay(result, path, *, fps: float = 60.0, hand_width: float = 0.3) -> Path:
    """Write an HTML replay of a ``DribblingResult``: the ball (orange), the observer's estimate
    (translucent blue), the hand plate at the spring anchor height (grey) and the floor."""
    from pydrake.geometry import Box, Meshcat, MeshcatAnimation, Rgba, Sphere
    from pydrake.math import RigidTransform

    r_B = result.metadata.get("ball", {}).get("r_B", 0.121)
    meshcat = Meshcat()
    meshcat.Delete()
    meshcat.SetObject("floor", Box(1.0, 1.0, 0.01), Rgba(0.6, 0.6, 0.55, 1.0))
    meshcat.SetTransform("floor", RigidTransform([0.0, 0.0, -0.005]))
    meshcat.SetObject("ball", Sphere(r_B), Rgba(0.9, 0.45, 0.1, 1.0))
    meshcat.SetObject("observer", Sphere(r_B * 1.02), Rgba(0.2, 0.4, 0.9, 0.3))
    meshcat.SetObject("hand", Box(hand_width, hand_width, 0.01), Rgba(0.5, 0.5, 0.5, 0.8))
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
