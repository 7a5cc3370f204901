"""Small 3-vector helpers for the per-integrator-stage Python code.

``numpy.cross`` handles arbitrary shapes and axes (axis normalisation, ``moveaxis``), which on
3-vectors costs about ten times the product itself. ``cross`` is the same product for two
3-vectors, written out, for the 1 kHz code on numpy 3-vectors (observers, wrench estimator,
solidification). The per-stage contact laws of ``Ball6D`` go further and work on Python floats
(``Ball6D._contact``).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def cross(a: np.ndarray | Sequence[float], b: np.ndarray | Sequence[float]) -> np.ndarray:
    """a x b for two 3-vectors (equal to ``numpy.cross(a, b)``)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
