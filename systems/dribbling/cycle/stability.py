"""Stability regions of the dribbling cycle over (A, T) (Fig. 15) and their inscribed circles
(Fig. 16), Section III-C of Haddadin et al. (T-RO 2018), by the analytic route (error map (45))
or the exact route (Poincare multipliers of the attracting orbit, ``poincare_eigenvalues``).
"""
from __future__ import annotations

import os
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from systems.common.long_runs import identity_of, open_journal, run_batches
from systems.common.progress import progress_or_none
from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle.analytic import VALID, cycle_grid, solve_cycles
from systems.dribbling.cycle.poincare import ENGINES, analytic_guesses, poincare_eigenvalues
from systems.dribbling.hand import HandParams


@dataclass
class StabilityRegion:
    """Result of ``stability_region``: arrays of shape (len(T_values), len(A_values)).

    ``exists``: a valid dribbling cycle was found; ``spectral_radius``: of the error map (NaN
    where no cycle); ``stable = exists & spectral_radius < 1``; ``condition``: failure code of
    ``CONDITIONS`` per point (analytic route) or -1 (Poincare route, see ``reason``);
    ``edges`` (property): the grid edges the stable region touches (``region_edges``; a region
    that touches one is not enclosed by the grid).
    """

    K_H: float
    z0: float
    A_values: np.ndarray
    T_values: np.ndarray
    exists: np.ndarray
    spectral_radius: np.ndarray
    condition: np.ndarray
    method: str
    variant: str
    reason: np.ndarray | None = None

    @property
    def stable(self) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return self.exists & (np.nan_to_num(self.spectral_radius, nan=np.inf) < 1.0)

    @property
    def edges(self) -> tuple[str, ...]:
        return region_edges(self)


def _poincare_point(args: tuple[BallParams, float, float, float, float, str, Any]) -> dict[str, Any]:
    """One grid point of the Poincare route (module level so that process executors can pickle
    it), as plain data (a journal batch)."""
    ball, A, z0, T, p, engine, guess = args
    res = poincare_eigenvalues(ball, HandParams(A=A, z0=z0, T=T, p=p), engine=engine, analytic_guess=guess)
    return dict(found=bool(res.found), spectral_radius=float(res.spectral_radius) if res.found else float("nan"),
                reason=res.reason)


def stability_region(K_H: float, z0: float, A_values: ArrayLike, T_values: ArrayLike, method: str = "analytic", *,
                     ball: BallParams | None = None, p: float = 0.8, variant: str = "paper",
                     onset: str = "parabola", progress: bool = False, executor: Executor | None = None,
                     engine: str = "events", journal: str | os.PathLike[str] | None = None,
                     resume: bool = False) -> StabilityRegion:
    """Cycle existence and spectral radius over a grid of hand amplitudes and periods (Fig. 15).

    Args:
        K_H: hand stiffness [N/m]; z0: hand offset [m]; A_values, T_values: 1-D grids.
        method: "analytic" (vectorised analytic cycle + error map (45)) or "poincare"
            (``poincare_eigenvalues`` per grid point: the multipliers of the attracting orbit).
        ball: other ball parameters (K_H overrides ``ball.K_H``); p: slow-wave share.
        variant: error map used by the analytic route ("paper" or "saltation").
        executor: for the Poincare route, any ``concurrent.futures.Executor`` (or dask.distributed's
            ``Client.get_executor()``): the grid points go to ``executor.map``; None runs them
            in this process. The result does not depend on the executor.
        engine: the Poincare route's period map, "events" (exact flow) or "drake".
        journal, resume: the Poincare route keeps each finished grid point in the journal at the
            path ``journal`` (``systems.common.long_runs``) as it finishes; ``resume=True``
            continues the journal of an interrupted run with the same arguments, computing only
            the missing points (the region equals that of an uninterrupted run).
    """
    ball = (ball or BallParams()).with_(K_H=float(K_H))
    HandParams(z0=float(z0), p=float(p))  # validates z0 and p
    A_values = np.asarray(A_values, dtype=float).ravel()
    T_values = np.asarray(T_values, dtype=float).ravel()
    for name, arr in (("A_values", A_values), ("T_values", T_values)):
        if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"{name} must be a non-empty array of finite positive values; got {arr!r}")
    if method == "analytic":
        AA, TT = np.meshgrid(A_values, T_values)
        P = cycle_grid(ball, HandParams(z0=float(z0), p=float(p)), A=AA, T=TT)
        (x1, x2, m, code, rho), _ = solve_cycles(P, onset, variant)
        exists = code == VALID
        rho = np.where(exists, rho, np.nan)
        return StabilityRegion(float(K_H), float(z0), A_values, T_values, exists, rho, code,
                               method, variant)
    if method == "poincare":
        shape = (T_values.size, A_values.size)
        exists = np.zeros(shape, bool)
        rho = np.full(shape, np.nan)
        reason = np.empty(shape, dtype=object)
        if engine not in ENGINES:
            raise ValueError(f"engine = {engine!r} is not one of {ENGINES}")
        bar = progress_or_none(progress, shape[0] * shape[1], "Poincare grid, points")
        # the analytic first guesses of all points in one vectorised solve
        AA, TT = np.meshgrid(A_values, T_values)
        tg, zg, vg = analytic_guesses(ball, HandParams(z0=float(z0), p=float(p)), AA, TT)
        guesses = [False if np.isnan(a) else (float(a), (float(b), float(c)))
                   for a, b, c in zip(tg.ravel(), zg.ravel(), vg.ravel())]
        points = [(ball, float(A), float(z0), float(T), float(p), engine, g)
                  for (T, A), g in zip(((T, A) for T in T_values for A in A_values), guesses)]
        jour = open_journal(journal, dict(runner="stability_region", method="poincare", ball=identity_of(ball),
                                          z0=float(z0), p=float(p), A_values=A_values, T_values=T_values,
                                          engine=engine), resume=resume)
        tasks = [(divmod(k, shape[1]), pt) for k, pt in enumerate(points)]
        values = run_batches(_poincare_point, tasks, journal=jour, executor=executor, progress=bar)
        for ((i, j), _), v in zip(tasks, values):
            exists[i, j], rho[i, j], reason[i, j] = v["found"], v["spectral_radius"], v["reason"]
        if bar:
            bar.close()
        return StabilityRegion(float(K_H), float(z0), A_values, T_values, exists, rho,
                               np.full(shape, -1), method, "poincare", reason)
    raise ValueError(f"method = {method!r} is not one of ('analytic', 'poincare')")


#: Names of the grid edges in ``Circle.edge``.
GRID_EDGES = ("A_min", "A_max", "T_min", "T_max")


@dataclass
class Circle:
    """Largest circle inscribed in a stable region, in (A [m], T [s]) coordinates (Fig. 16).

    ``edge``: None when the circle is bounded by computed points that are not stable (an
    inscribed circle of the region); else the names of the grid edges (``GRID_EDGES``) that
    limit it: the stable region runs into that edge of the grid, so the circle is not known to
    be inscribed (``domain_bounded=False``: it reaches beyond the grid, where nothing was
    computed) or is cut by the grid (``domain_bounded=True``: ``r_C`` is a lower bound). A
    circle with an ``edge`` is a bound of the search range, not a result.
    """

    A_C: float
    T_C: float
    r_C: float
    edge: tuple[str, ...] | None = None


def region_edges(region: StabilityRegion) -> tuple[str, ...]:
    """The grid edges (``GRID_EDGES``) that the stable region of ``region`` touches."""
    st = region.stable
    if not st.any():
        return ()
    touch = (st[:, 0].any(), st[:, -1].any(), st[0, :].any(), st[-1, :].any())
    return tuple(name for name, t in zip(GRID_EDGES, touch) if t)


def inscribed_circle(region: StabilityRegion | ArrayLike, T_values: ArrayLike | None = None,
                     stable: ArrayLike | None = None, *, domain_bounded: bool = False) -> Circle:
    """The largest circle inside the stable region (Fig. 16), centre on a grid point.

    Call with a ``StabilityRegion``, or with ``(A_values, T_values, stable)`` where ``stable``
    is a boolean array of shape (len(T_values), len(A_values)).

    The radius is the Euclidean distance in the (A, T) plane (m and s mixed, as in the paper's
    Table I) from the centre to the nearest grid point that is not stable. With
    ``domain_bounded=True`` the grid edges also bound the circle (use it when the grid does not
    enclose the region). Either way ``Circle.edge`` names the grid edges the circle reaches
    (the region is not enclosed there: the circle is a bound, not a result). Returns NaNs if
    nothing is stable.
    """
    if not isinstance(region, StabilityRegion):
        A_values = np.asarray(region, float).ravel()
        T_values = np.asarray(T_values, float).ravel()
        stable = np.asarray(stable, bool)
        if stable.shape != (T_values.size, A_values.size):
            raise ValueError(f"stable has shape {stable.shape}; expected (len(T_values), len(A_values)) = "
                             f"{(T_values.size, A_values.size)}")
        region = StabilityRegion(np.nan, np.nan, A_values, T_values, stable, np.where(stable, 0.0, np.nan),
                                 np.zeros(stable.shape, int), "given", "given")
    stable = region.stable
    if not np.any(stable):
        return Circle(np.nan, np.nan, np.nan)
    AA, TT = np.meshgrid(region.A_values, region.T_values)
    # Boundary candidates: unstable points with a stable 4-neighbour.
    unstable = ~stable
    pad = np.pad(stable, 1, constant_values=False)
    neigh = pad[:-2, 1:-1] | pad[2:, 1:-1] | pad[1:-1, :-2] | pad[1:-1, 2:]
    border = unstable & neigh
    cA, cT = AA[stable], TT[stable]
    if np.any(border):
        bA, bT = AA[border], TT[border]
        # Chunked nearest-border distance.
        d = np.empty(cA.size)
        for s in range(0, cA.size, 2048):
            dA = cA[s:s + 2048, None] - bA[None]
            dT = cT[s:s + 2048, None] - bT[None]
            d[s:s + 2048] = np.sqrt(np.min(dA * dA + dT * dT, axis=1))
    else:
        d = np.full(cA.size, np.inf)
    edges = np.stack([cA - region.A_values.min(), region.A_values.max() - cA,
                      cT - region.T_values.min(), region.T_values.max() - cT])
    d_border = d
    if domain_bounded or not np.any(border):
        d = np.minimum(d, edges.min(axis=0))
    k = int(np.argmax(d))
    # a grid edge limits the circle where it is nearer than every computed point that is not
    # stable (the circle reaches beyond the grid, or, domain_bounded, is cut by it), or where the
    # circle touches an edge that the region runs into (a larger circle may lie beyond it)
    touched = region_edges(region)
    crossed = tuple(name for name, e in zip(GRID_EDGES, edges[:, k])
                    if e <= d[k] * (1 + 1e-12) and (e < d_border[k] * (1 - 1e-12) or name in touched))
    return Circle(float(cA[k]), float(cT[k]), float(d[k]), crossed or None)
