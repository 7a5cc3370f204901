"""Operating points of 1-DoF dribbling over the hand stiffness, Sections III-D and III-E of
Haddadin et al. (T-RO 2018): energy and peak power/force of a cycle (46)-(49), the power curve
over K_H (Figs. 11, 13, 14), cycles of equal energy (Fig. 17) and the robust operating points
of Table I.
"""
from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from systems.common.validation import require_positive, require_range
from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle.analytic import (
    VALID,
    AnalyticCycle,
    NoCycleError,
    analytic_cycle,
    cycle_grid,
    solve_cycles,
)
from systems.dribbling.cycle.poincare import limit_cycle
from systems.dribbling.cycle.stability import StabilityRegion, inscribed_circle, stability_region
from systems.dribbling.hand import HandParams

_log = logging.getLogger(__name__)

#: The (A [m], T [s]) ranges of the Table I maps (the paper states none). They enclose every
#: stable region of the six stiffnesses on both maps: no cycle exists beyond
#: A = 0.79 m at any of them (the existence regions end at 0.61 m for K_H = 100 N/m ... 0.78 m for
#: 5000 N/m), and the shortest stable period is 0.063 s (K_H = 5000 N/m, whose contact lasts about
#: pi sqrt(m_B / K_H) = 34 ms). The former range [0.01, 0.40] m x [0.15, 0.90] s cut the exact
#: map's regions at T = 0.15 s (K_H = 1000, 5000) and at A = 0.40 m (every stiffness), so the
#: circles at K_H 1000 / 5000 were centred on the grid's edge (T_C = 0.15 s).
TABLE_I_A_RANGE = (0.01, 0.80)
TABLE_I_T_RANGE = (0.05, 0.90)


def cycle_energy(ball: BallParams, hand: HandParams, *, n: int = 4001, onset: str = "parabola") -> dict[str, Any]:
    """E_B, E_S, W_S, P_S (46)-(49) over one analytic cycle, plus ``P_max`` and ``F_max``."""
    cyc = analytic_cycle(ball, hand, onset=onset)
    e: dict[str, Any] = cyc.energy(n)
    e["P_max"] = float(np.max(e["P_S"]))
    e["F_max"] = float(np.max(e["F"]))
    e["cycle"] = cyc
    return e


def peak_power_curve(K_H_values: ArrayLike, hand: HandParams = HandParams(), *, ball: BallParams | None = None,
                     onset: str = "parabola", route: str = "analytic") -> dict[str, Any]:
    """Peak power P_max (and F_max) over hand stiffness for a fixed hand trajectory (Fig. 14).

    ``route="analytic"`` uses the analytic cycle (24)-(31); ``route="simulation"`` the
    attracting limit cycle (Poincare route, continuation along K_H; each K_H is also searched
    on its own, so the result does not depend on the first stiffness), which also exists where
    the analytic method's assumptions fail. Returns arrays ``K_H, P_max, F_max`` (NaN where no
    cycle exists), the minimiser ``K_H_opt`` of P_max on the grid, refined by a parabola in
    log K_H through its neighbours, and ``K_H_opt_bound`` (``grid_minimum``): None for an interior
    minimum, "lo" / "hi" when the smallest P_max is at the first / last stiffness with a cycle
    (then ``K_H_opt`` is that grid value, a bound: the minimum is at or beyond it).
    """
    ball = ball or BallParams()
    K = np.asarray(K_H_values, float).ravel()
    Pm = np.full(K.size, np.nan)
    Fm = np.full(K.size, np.nan)
    if route not in ("analytic", "simulation"):
        raise ValueError(f"route = {route!r} is not one of ('analytic', 'simulation')")
    prev = None
    for i, k in enumerate(K):
        if route == "simulation":
            o = limit_cycle(ball.with_(K_H=float(k)), hand, previous=prev)
            if o is not None:
                prev = o["poincare"]
                Pm[i], Fm[i] = o["P_max"], o["F_max"]
            continue
        try:
            e = cycle_energy(ball.with_(K_H=float(k)), hand, onset=onset)
        except NoCycleError:
            continue
        Pm[i], Fm[i] = e["P_max"], e["F_max"]
    K_opt, bound = grid_minimum(K, Pm, log=True)
    return dict(K_H=K, P_max=Pm, F_max=Fm, K_H_opt=K_opt, K_H_opt_bound=bound)


def grid_minimum(x: ArrayLike, y: ArrayLike, *, log: bool = False,
                 refine: bool = True) -> tuple[float, Literal["lo", "hi"] | None]:
    """``(x_min, bound)``: where ``y`` (NaN: no value) is smallest over the sorted grid ``x``,
    refined by a parabola through the minimum and its two neighbours (in log x with ``log``)
    when both have values and it opens upwards. ``bound`` is None for an interior minimum, and
    "lo" / "hi" when the smallest value is at the first / last grid point with a value: then
    ``x_min`` is that grid point, a bound of the search range (the minimum is at or beyond it),
    not a minimiser. (NaN, None) when ``y`` has no value."""
    x = np.asarray(x, float).ravel()
    y = np.asarray(y, float).ravel()
    ok = np.flatnonzero(np.isfinite(y))
    if ok.size == 0:
        return float("nan"), None
    i = int(ok[np.argmin(y[ok])])
    if i == ok[0] or i == ok[-1]:
        return float(x[i]), "lo" if i == ok[0] else "hi"
    x_opt = float(x[i])
    if refine and np.all(np.isfinite(y[i - 1:i + 2])):
        u = np.log(x[i - 1:i + 2]) if log else x[i - 1:i + 2]
        a, b, _ = np.polyfit(u, y[i - 1:i + 2], 2)
        if a > 0:
            x_opt = float(np.exp(-b / (2 * a)) if log else -b / (2 * a))
    return x_opt, None


def same_energy_cycles(E_target: float, K_H_values: ArrayLike, *, A: float = 0.17, z0: float = 0.6, p: float = 0.8,
                       T_bounds: tuple[float, float] = (0.2, 1.0),
                       ball: BallParams | None = None) -> list[AnalyticCycle | None]:
    """Dribbling at the same energy level with different stiffnesses (Fig. 17).

    For each K_H, the hand period T (amplitude ``A`` and offset ``z0`` fixed) is found by
    bisection such that the ball energy E_B at separation (cycle state I) equals ``E_target``
    (to round-off). Returns a list of ``AnalyticCycle`` (None where no cycle with that energy
    exists, or where the bracket holds parameters without a cycle: then no root is reported).
    """
    ball = ball or BallParams()
    require_positive("E_target", E_target)

    def energy(b: BallParams, T: ArrayLike) -> np.ndarray:
        (x1, x2, m, code, rho), _ = solve_cycles(cycle_grid(b, HandParams(A=A, z0=z0, p=p), T=np.asarray(T, float)),
                                           "parabola")
        return np.where(code == VALID, b.m_B * b.g * x1 + 0.5 * b.m_B * x2 * x2, np.nan)

    out: list[AnalyticCycle | None] = []
    for k in np.atleast_1d(K_H_values):
        b = ball.with_(K_H=float(k))
        Ts = np.linspace(T_bounds[0], T_bounds[1], 161)
        f = energy(b, Ts) - E_target
        idx = np.where(np.isfinite(f[:-1]) & np.isfinite(f[1:]) & (np.sign(f[:-1]) != np.sign(f[1:])))[0]
        if idx.size == 0:
            out.append(None)
            continue
        lo, hi = Ts[idx[0]], Ts[idx[0] + 1]
        flo = f[idx[0]]
        for _ in range(60):     # bisection to one ulp: the 5 ms bracket halves each step, so 60 always get there
            mid = 0.5 * (lo + hi)
            fm = float(energy(b, [mid])[0]) - E_target
            if not np.isfinite(fm):     # no cycle inside the bracket: no root to report
                _log.warning("same_energy_cycles: K_H = %g N/m: no cycle at T = %.6f s inside the bracket, "
                             "no cycle of that energy reported", float(k), mid)
                lo = None
                break
            if np.sign(fm) == np.sign(flo):
                lo, flo = mid, fm
            else:
                hi = mid
            if hi - lo <= 4 * np.finfo(float).eps * hi:
                break
        out.append(None if lo is None else analytic_cycle(b, HandParams(A=A, z0=z0, T=float(0.5 * (lo + hi)), p=p)))
    return out


#: Table I of the paper (K_H, A_C, T_C, f_C, r_C, zdot_Cmax, zddot_Cmax, P_max, F_max).
PAPER_TABLE_I = np.array([
    [50, 0.2027, 0.5200, 2.4040, 0.0538, 1.5305, 11.5590, 13.6918, 12.7022],
    [100, 0.1715, 0.4606, 2.7137, 0.0756, 1.4617, 12.4620, 10.4531, 11.4802],
    [200, 0.1348, 0.4045, 3.0905, 0.0767, 1.3086, 12.70533, 10.5489, 12.8450],
    [500, 0.1474, 0.4102, 3.0470, 0.0805, 1.4113, 13.5093, 12.9995, 17.0401],
    [1000, 0.1045, 0.3574, 3.4972, 0.0650, 1.1485, 12.6185, 16.5415, 22.2808],
    [5000, 0.0583, 0.3200, 3.9066, 0.0296, 0.7153, 8.7794, 32.9895, 44.7021],
])
TABLE_I_COLUMNS = ("K_H", "A_C", "T_C", "f_C", "r_C", "zdot_Cmax", "zddot_Cmax", "P_max", "F_max")


def operating_point_table(K_H_values: Sequence[float] | np.ndarray = (50, 100, 200, 500, 1000, 5000),
                          z0: float = 0.6, *, A_values: ArrayLike | None = None, T_values: ArrayLike | None = None,
                          p: float = 0.8,
                          fig11_hand: HandParams = HandParams(A=0.17, z0=0.6, T=0.52),
                          ball: BallParams | None = None, variant: str = "paper",
                          simulate: bool = False) -> dict[str, Any]:
    """Table I: robust operating point per stiffness and the Fig. 11 peak power and force.

    For each K_H: the analytic stability region (``stability_region``) on the grid
    ``A_values x T_values`` (default ``TABLE_I_A_RANGE`` x ``TABLE_I_T_RANGE``, 160 x 160), its
    inscribed circle (A_C, T_C, r_C; ``circle_edge``: the grid edges that limit it, None where
    the circle is inscribed in the region: a circle with an edge is a bound of the grid, not a
    result), f_C = 1/(p T_C) (the paper's column equals 1/(p T_C), the frequency
    of the slow half-wave's full sine, not 1/T_C), the hand's maximal velocity A w1 and the
    slow-wave acceleration A w1^2 at the centre (the paper's columns; the fast half-wave reaches
    A w1 w2 = A w1^2 p/(1-p), reported as ``zddot_Cmax_fast``), and P_max, F_max of the analytic
    cycle with ``fig11_hand`` (NaN where that cycle does not exist).

    With ``simulate=True`` the P_max and F_max of the Drake limit cycle for ``fig11_hand``
    (Poincare route; it exists also where the analytic cycle does not) are added as
    ``P_max_sim`` and ``F_max_sim``.

    Returns a dict of column arrays, keys as ``TABLE_I_COLUMNS`` plus ``zddot_Cmax_fast``,
    ``f_cycle`` (= 1/T_C), ``circle_edge`` (a list) and ``regions``.
    """
    ball = ball or BallParams()
    require_range("p", p, 0.5, 1.0, hi_open=True)
    A_values = np.linspace(*TABLE_I_A_RANGE, 160) if A_values is None else np.asarray(A_values, float)
    T_values = np.linspace(*TABLE_I_T_RANGE, 160) if T_values is None else np.asarray(T_values, float)
    cols: dict[str, list[float]] = {k: [] for k in TABLE_I_COLUMNS}
    cols["zddot_Cmax_fast"] = []
    cols["f_cycle"] = []
    regions: list[StabilityRegion] = []
    edges: list[tuple[str, ...] | None] = []
    for K in K_H_values:
        reg = stability_region(K, z0, A_values, T_values, ball=ball, p=p, variant=variant)
        regions.append(reg)
        circ = inscribed_circle(reg)
        edges.append(circ.edge)
        if circ.edge:
            _log.warning("Table I, K_H = %g N/m (%s map): the stable region runs into the grid edge %s; its circle "
                         "is a bound of the grid, not an inscribed circle", float(K), variant, ", ".join(circ.edge))
        w1 = np.pi / (p * circ.T_C)
        w2 = np.pi / ((1 - p) * circ.T_C)
        try:
            e = cycle_energy(ball.with_(K_H=float(K)), fig11_hand)
            Pm, Fm = e["P_max"], e["F_max"]
        except NoCycleError:
            Pm, Fm = np.nan, np.nan
        for k, v in (("K_H", K), ("A_C", circ.A_C), ("T_C", circ.T_C), ("f_C", 1 / (p * circ.T_C)),
                     ("r_C", circ.r_C), ("zdot_Cmax", circ.A_C * w1), ("zddot_Cmax", circ.A_C * w1 ** 2),
                     ("P_max", Pm), ("F_max", Fm), ("zddot_Cmax_fast", circ.A_C * w1 * w2),
                     ("f_cycle", 1 / circ.T_C)):
            cols[k].append(float(v))
    out: dict[str, Any] = {k: np.array(v) for k, v in cols.items()}
    out["circle_edge"] = edges
    out["regions"] = regions
    if simulate:
        sim = peak_power_curve(K_H_values, fig11_hand, ball=ball, route="simulation")
        out["P_max_sim"], out["F_max_sim"] = sim["P_max"], sim["F_max"]
    return out
