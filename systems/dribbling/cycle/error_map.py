"""Error map of the analytic dribbling cycle, eqs. (32)-(45) of Haddadin et al. (T-RO 2018).

Error map (45): ``M = M44 M43 M40 M35``. The paper's floor matrix (40) is diag(-1, COR); the
exact first-order (saltation) matrix of the impact (3) at the impact state is
``[[-COR, 0], [-(1 + COR) g / z_2BII^-, -COR]]``. ``AnalyticCycle.error_map()`` returns the
paper's product; ``error_map("saltation")`` the product with the exact impact matrix, which is
the true linearised period map of the analytic cycle. Both are compared with the Poincare
multipliers of the Drake simulation in the tests and the notebook.

The partial maps are (35) (first flight), (40) (floor impact), (43) (second flight) and (44)
(hand contact); (45) is their product. Everything is vectorised over grids of cycles: the
arguments are arrays of transition times and a ``CycleGrid`` of parameters
(``systems.dribbling.cycle.analytic``), with the 2 x 2 matrices in the last two axes.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike


class ErrorMapParams(Protocol):
    """What the partial maps read of a parameter grid (a ``CycleGrid`` of
    ``systems.dribbling.cycle.analytic``, which imports this module): the period ``T`` [s], the
    floor's ``COR``, gravity ``g`` [m/s^2] and the contact frequency ``c`` = sqrt(K_H / m_B) [rad/s]."""

    @property
    def T(self) -> np.ndarray: ...

    @property
    def COR(self) -> np.ndarray: ...

    @property
    def g(self) -> np.ndarray: ...

    @property
    def c(self) -> np.ndarray: ...


#: The partial maps of ``partial_error_maps``: (M35, M40, S40, M43, M44), each (..., 2, 2).
PartialMaps = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def partial_error_maps(m: Mapping[str, ArrayLike], P: ErrorMapParams) -> PartialMaps:
    """Partial error maps (35), (40) [paper and saltation], (43), (44) as arrays (..., 2, 2).

    ``m`` holds the transition times ``t2``, ``t3`` and the impact velocity ``v2m`` (z_2BII^-);
    ``P`` the parameters (attributes ``T``, ``COR``, ``g`` and the contact frequency ``c``).
    Returns ``(M35, M40, S40, M43, M44)`` with ``S40`` the exact (saltation) impact matrix.
    """
    t2, t3, v2m = (np.asarray(m[k], dtype=float) for k in ("t2", "t3", "v2m"))
    T = P.T
    shape = np.shape(t2)
    one = np.ones(shape)
    zero = np.zeros(shape)

    def mat(a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike) -> np.ndarray:
        return np.stack([np.stack([a, b], -1), np.stack([c, d], -1)], -2)

    M35 = mat(one, t2, zero, one)
    M40 = mat(-one, zero, zero, P.COR * one)
    with np.errstate(divide="ignore", invalid="ignore"):
        salt = -(1 + P.COR) * P.g / v2m
    S40 = mat(-P.COR * one, zero, salt, -P.COR * one)
    M43 = mat(one, t3 - t2, zero, one)
    c = P.c * one
    d = T - t3
    M44 = mat(np.cos(c * d), np.sin(c * d) / c, -c * np.sin(c * d), np.cos(c * d))
    return M35, M40, S40, M43, M44


def spectral_radius_2x2(M: np.ndarray) -> np.ndarray:
    """max |lambda| of 2 x 2 matrices in the last two axes (closed form from trace and determinant)."""
    tr = M[..., 0, 0] + M[..., 1, 1]
    det = M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    disc = tr * tr / 4 - det
    sq = np.sqrt(np.abs(disc))
    real = disc >= 0
    rho_real = np.maximum(np.abs(tr / 2 + sq), np.abs(tr / 2 - sq))
    rho_cplx = np.sqrt(np.abs(det))
    return np.where(real, rho_real, rho_cplx)


def compose_error_map(maps: PartialMaps, variant: str) -> np.ndarray:
    """(45): M44 M43 M40 M35 (``variant="paper"``) or with the saltation matrix S40 in place of
    (40) (``variant="saltation"``)."""
    M35, M40, S40, M43, M44 = maps
    if variant == "paper":
        floor = M40
    elif variant == "saltation":
        floor = S40
    else:
        raise ValueError(f"variant = {variant!r} is not one of ('paper', 'saltation')")
    return M44 @ M43 @ floor @ M35
