"""The one pose layout of the project's pose ports (``hand_pose``, ``desired_pose``, ...):
a 12-vector [p (3), R flattened column by column (9)] with p and R of the frame in {W}."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

POSE_SIZE = 12


def pose_vector(p: ArrayLike, R: ArrayLike) -> np.ndarray:
    """The 12-vector [p, R[:, 0], R[:, 1], R[:, 2]]."""
    return np.concatenate([np.asarray(p, float).ravel(), np.asarray(R, float).reshape(3, 3).ravel(order="F")])


def pose_from_vector(x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of ``pose_vector``: ``(p (3,), R (3, 3))``."""
    x = np.asarray(x, float)
    return x[:3], x[3:12].reshape(3, 3, order="F")
