"""Figures and tables of the 1-DoF dribbling analysis (Haddadin et al., T-RO 2018), computed from
the library: Figs. 11, 13, 14 (energy and power over the limit cycle), 15-16 (stability regions
and inscribed circles), 17 (same energy, two stiffnesses), 19 (observer epsilon-delta
regions), 20 (simulation with observer), Table I, and the comparison of the analytic error map
with the Poincare multipliers of the Drake diagram.

Every ``figN`` function takes an output folder, writes ``figN_*.png`` and ``figN_*.npz`` there,
and returns the data it plotted.
"""
from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from systems.common.long_runs import identity_of, journal_part, open_journal
from systems.common.validation import check_fields, require_int, require_positive
from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle import (
    PAPER_TABLE_I,
    TABLE_I_COLUMNS,
    NoCycleError,
    analytic_cycle,
    inscribed_circle,
    limit_cycle,
    operating_point_table,
    poincare_eigenvalues,
    same_energy_cycles,
    stability_region,
)
from systems.dribbling.cycle.operating_points import TABLE_I_A_RANGE, TABLE_I_T_RANGE, grid_minimum
from systems.dribbling.cycle.poincare import PoincareResult, cycle_of_orbit
from systems.dribbling.cycle.stability import StabilityRegion
from systems.dribbling.hand import HandParams
from systems.dribbling.observer1d import observer_delta, observer_error_map

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Limit cycles by hand stiffness K_H [N/m] (``limit_cycle``'s dicts; None: no dribbling orbit).
Cycles = Mapping[float, Mapping[str, Any] | None]

FIG11_HAND = HandParams(A=0.17, z0=0.6, T=0.52, p=0.8)
FIG11_STIFFNESSES = (50.0, 100.0, 200.0, 500.0)
TABLE_I_STIFFNESSES = (50.0, 100.0, 200.0, 500.0, 1000.0, 5000.0)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_logger = logging.getLogger(__name__)


def _log(msg: str) -> None:
    _logger.info(msg)


def simulated_cycles(K_values: Sequence[float] | np.ndarray, hand: HandParams = FIG11_HAND,
                     ball: BallParams | None = None, *, journal: str | os.PathLike[str] | None = None,
                     resume: bool = False) -> dict[float, dict[str, Any] | None]:
    """Drake limit cycles (``systems.dribbling.cycle.poincare.limit_cycle``, continuation in K_H)
    keyed by K_H; None where there is no dribbling orbit. Progress in the module's log.

    ``journal``: a path (``systems.common.long_runs``) where each stiffness's orbit (its
    ``PoincareResult``: the cycle is rebuilt from the fixed point, ``cycle_of_orbit``) is written
    as it is found; ``resume=True`` continues an interrupted sweep with the same arguments: the
    finished stiffnesses are read back (and continue the continuation) instead of searched."""
    ball = ball or BallParams()
    j = open_journal(journal, dict(runner="simulated_cycles", K_values=[float(K) for K in K_values],
                                   hand=identity_of(hand), ball=identity_of(ball)), resume=resume)
    out: dict[float, dict[str, Any] | None] = {}
    prev = None
    for K in K_values:
        b, key = ball.with_(K_H=float(K)), ("K_H", repr(float(K)))
        if j is not None and key in j:      # finished before the interruption: rebuilt from its fixed point
            res = j.completed[key]
            o = None if res is None else cycle_of_orbit(b, hand, PoincareResult.from_plain(res))
        else:
            o = limit_cycle(b, hand, previous=prev)
            if j is not None:    # floats go through the journal exactly: the rebuilt cycle is this one
                j.record(key, None if o is None else o["poincare"].as_plain())
        out[float(K)] = o
        if o is None:
            _log(f"  K_H = {K:g}: no dribbling orbit")
            continue
        prev = o["poincare"]
        _log(f"  K_H = {K:g}: orbit found, |lambda| = {o['spectral_radius']:.4f}, P_max = {o['P_max']:.2f} W")
    return out


def contact_intervals(t: ArrayLike, in_contact: ArrayLike) -> list[tuple[float, float]]:
    """[(t_start, t_end), ...] of the runs of True in the sampled boolean ``in_contact`` (the
    sample times where the run starts and ends; a run open at either end is closed there)."""
    t = np.asarray(t, float)
    m = np.asarray(in_contact, bool)
    if t.size == 0 or not m.any():
        return []
    d = np.diff(np.concatenate(([0], m.astype(int), [0])))
    starts, ends = np.where(d == 1)[0], np.where(d == -1)[0] - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def draw_fig11_13(cycles: Cycles, r_B: float | None = None) -> tuple[Figure, Figure]:
    """The Fig. 11 and Fig. 13 matplotlib figures of ``fig11_13_14`` from the limit cycles
    ``cycles[K_H]`` (None: no orbit); returns ``(fig11, fig13)``, not saved, not closed. In
    Fig. 11 the hand-contact interval of each cycle (spring compression z_B + r_B - z_hand > 0)
    is shaded grey (nested intervals add up) with its start and end dotted in the cycle's colour."""
    plt = _plt()
    r_B = BallParams().r_B if r_B is None else float(r_B)
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    fig2, ax2 = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for i, (K, o) in enumerate(cycles.items()):
        if o is None:
            continue
        col = f"C{i}"
        ax[0].plot(o["t"], o["z_ball"], color=col, label=f"K_H = {K:g} N/m")
        # the energy up to the next floor impact (its last sample, at t = T, is before or after
        # that impact depending on the event order) and the impact's loss as a drop at T for every K_H
        t_c, E_c = np.asarray(o["t"]), np.asarray(o["E_total"])
        ax[1].plot(t_c[:-1], E_c[:-1], color=col, label=f"K_H = {K:g}")
        ax[1].plot([t_c[-1], t_c[-1]], [E_c[-2], E_c[0]], color=col, ls=":", lw=1.2)
        ax2[0].plot(o["t"], o["W_S"], color=col, label=f"K_H = {K:g}")
        ax2[1].plot(o["t"], o["P_S"], color=col, label=f"K_H = {K:g}")
        compression = np.asarray(o["z_ball"]) + r_B - np.asarray(o["z_hand"])
        for t0, t1 in contact_intervals(o["t"], compression > 0):
            for a in ax:
                a.axvspan(t0, t1, color="0.5", alpha=0.09, lw=0)
                a.axvline(t0, color=col, lw=0.9, ls=":")
                a.axvline(t1, color=col, lw=0.9, ls=":")
    first = next((o for o in cycles.values() if o is not None), None)
    if first is not None:
        ax[0].plot(first["t"], first["z_hand"] - r_B, "k--", lw=1, label="hand z - r_B")
        ax[0].axvspan(np.nan, np.nan, color="0.5", alpha=0.18, lw=0,
                      label="hand contact (z_B + r_B > z_hand);\nstart/end dotted in the K_H colour")
    ax[0].set_ylabel("z_B [m]")
    ax[1].set_ylabel("E_B + E_S [J]")
    ax[1].plot([], [], color="0.3", ls=":", lw=1.2, label="floor impact at t = T:\nthe energy falls back")
    ax[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax[1].set_xlabel("t since floor impact [s]")
    ax[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax[0].set_title("Fig. 11: limit cycles for one hand trajectory and several stiffnesses")
    ax2[0].set_ylabel("W_S [J]")
    ax2[1].set_ylabel("P_S [W]")
    ax2[1].set_xlabel("t since floor impact [s]")
    ax2[0].legend(fontsize=8)
    ax2[0].set_title("Fig. 13: work and power of the hand over one cycle")
    for a in (*ax, *ax2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig2.tight_layout()
    return fig, fig2


def fig11_13_14(out: str | os.PathLike[str], K_values: Sequence[float] | np.ndarray = FIG11_STIFFNESSES,
                K_curve: Sequence[float] | np.ndarray | None = None, *, journal: str | os.PathLike[str] | None = None,
                resume: bool = False) -> dict[str, Any]:
    """Fig. 11 (ball trajectory and energy per stiffness), Fig. 13 (work, power), Fig. 14
    (peak power over K_H) for the hand A = 0.17 m, z0 = 0.6 m, T = 0.52 s.

    The minimiser of the peak power on the K_H grid is ``K_H_opt``; ``K_H_opt_bound`` is "lo" /
    "hi" when it is the first / last stiffness with a cycle (a bound of the grid, not a minimum;
    ``grid_minimum``), else None. ``journal`` / ``resume``: the two stiffness sweeps keep their
    journals beside the path ``journal`` (``journal_part``: "fig11", "fig14")."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _log("Figs. 11/13: limit cycles of the Drake diagram")
    cycles = simulated_cycles(K_values, journal=journal_part(journal, "fig11"), resume=resume)
    fig, fig2 = draw_fig11_13(cycles)
    fig.savefig(out / "fig11_cycles_energy.png", dpi=120)
    fig2.savefig(out / "fig13_work_power.png", dpi=120)
    plt.close(fig)
    plt.close(fig2)
    # Fig. 14
    if K_curve is None:
        K_curve = np.geomspace(45, 650, 14)
    _log("Fig. 14: peak power over stiffness")
    curve = simulated_cycles(K_curve, journal=journal_part(journal, "fig14"), resume=resume)
    Ks = np.array(list(curve.keys()))
    P = np.array([np.nan if o is None else o["P_max"] for o in curve.values()])
    F = np.array([np.nan if o is None else o["F_max"] for o in curve.values()])
    order = np.argsort(Ks)
    K_opt, K_bound = grid_minimum(Ks[order], P[order], refine=False)
    if K_bound:
        _logger.warning("Fig. 14: the peak power is smallest at the %s end of the K_H grid (%g N/m): a bound, "
                        "not a minimum", K_bound, K_opt)
    fig, axp = plt.subplots(figsize=(7, 4))
    axp.semilogx(Ks, P, "o-", label="P_max, Drake limit cycle")
    axp.semilogx(PAPER_TABLE_I[:, 0], PAPER_TABLE_I[:, 7], "ks", mfc="none", label="paper, Table I")
    axp.axvline(K_opt, color="0.5", ls=":", label=(f"minimiser on grid: {K_opt:.0f} N/m" if not K_bound else
                                                   f"smallest at the grid's {K_bound} end: {K_opt:.0f} N/m (a bound)"))
    axp.set_xlabel("K_H [N/m]")
    axp.set_ylabel("peak power P_max [W]")
    axp.set_title("Fig. 14: peak power versus hand stiffness")
    axp.legend(fontsize=8)
    axp.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(out / "fig14_peak_power.png", dpi=120)
    plt.close(fig)
    np.savez(out / "fig14_peak_power.npz", K_H=Ks, P_max=P, F_max=F, K_H_opt=K_opt, K_H_opt_bound=K_bound or "")
    np.savez(out / "fig11_13_cycles.npz", allow_pickle=True, **{f"{k}_{int(K)}": v for K, o in cycles.items() if o is not None
                                            for k, v in o.items() if isinstance(v, np.ndarray) and v.ndim == 1})
    return dict(cycles=cycles, K_H=Ks, P_max=P, F_max=F, K_H_opt=K_opt, K_H_opt_bound=K_bound)


#: Colours of Fig. 15's layers: no cycle (axes background), the paper's stable region (filled)
#: and the exact impact map's stable-region border (dashed).
FIG15_NO_CYCLE = "0.85"
FIG15_STABLE_PAPER = "magenta"
FIG15_STABLE_EXACT = "k"


def draw_fig15(regions: Sequence[StabilityRegion], regions_saltation: Sequence[StabilityRegion]) -> Figure:
    """The Fig. 15 matplotlib figure of ``fig15_16_table1`` (not saved, not closed): per stiffness
    the spectral radius where a cycle exists (viridis; grey: no cycle), the paper's stable
    region (40) hatched and outlined in magenta, the exact impact map's stable region outlined black dashed;
    a legend below the panels names the layers."""
    plt = _plt()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    n = len(regions)
    cols = 3
    rows = int(np.ceil(n / cols))
    fig, axs = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows + 0.6), squeeze=False, layout="constrained")
    pc = None
    for ax, reg, reg_s in zip(axs.ravel(), regions, regions_saltation):
        ax.set_facecolor(FIG15_NO_CYCLE)
        img = np.where(reg.exists, reg.spectral_radius, np.nan)
        pc = ax.pcolormesh(reg.A_values, reg.T_values, img, vmin=0.0, vmax=2.0, shading="auto", cmap="viridis")
        if reg.stable.any():
            stable = reg.stable.astype(float)
            # hatched, so the spectral radius underneath stays readable
            cs = ax.contourf(reg.A_values, reg.T_values, stable, [0.5, 1.5], colors="none", hatches=["////"])
            cs.set_edgecolor(FIG15_STABLE_PAPER)
            cs.set_linewidth(0.0)
            ax.contour(reg.A_values, reg.T_values, stable, [0.5], colors=FIG15_STABLE_PAPER, linewidths=1.4)
        if reg_s.stable.any():
            ax.contour(reg_s.A_values, reg_s.T_values, reg_s.stable.astype(float), [0.5], colors=FIG15_STABLE_EXACT,
                       linewidths=0.9, linestyles="--")
        if not np.asarray(reg.exists).any():
            ax.text(0.5, 0.5, "no cycle in this (A, T) range", transform=ax.transAxes, ha="center", va="center",
                    fontsize=8)
        ax.set_title(f"K_H = {reg.K_H:g} N/m", fontsize=9)
        ax.set_xlabel("A [m]", fontsize=8)
        ax.set_ylabel("T [s]", fontsize=8)
    for ax in axs.ravel()[n:]:
        ax.axis("off")
    if pc is not None:
        fig.colorbar(pc, ax=axs.ravel().tolist(), label="spectral radius of (45) (where a cycle exists)")
    handles = [Patch(facecolor=FIG15_NO_CYCLE, edgecolor="0.5", label="no cycle"),
               Patch(facecolor="none", hatch="////", edgecolor=FIG15_STABLE_PAPER, lw=1.4,
                     label="stable, paper's error map (40)"),
               Line2D([], [], color=FIG15_STABLE_EXACT, ls="--", lw=0.9, label="stable-region border, exact impact map")]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("Fig. 15: cycle existence (coloured by spectral radius) and stability regions", fontsize=10)
    return fig


def draw_fig16(regions: Sequence[StabilityRegion], A: Sequence[float] | np.ndarray,
               T: Sequence[float] | np.ndarray) -> Figure:
    """The Fig. 16 matplotlib figure (inscribed circles of the paper-map stable regions), not
    saved, not closed."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.4, 8))
    for i, reg in enumerate(regions):
        c = inscribed_circle(reg)
        color = f"C{i}"
        if reg.stable.any():
            ax.contour(reg.A_values, reg.T_values, reg.stable.astype(float), [0.5], colors=color, linewidths=0.8)
        if np.isfinite(c.r_C):
            ax.add_patch(plt.Circle((c.A_C, c.T_C), c.r_C, fill=False, color=color, lw=2))
            ax.plot(c.A_C, c.T_C, "x", color=color, label=f"K_H = {reg.K_H:g} N/m: r_C = {c.r_C:.4f}")
    ax.plot(PAPER_TABLE_I[:, 1], PAPER_TABLE_I[:, 2], "ks", mfc="none", label="paper centres (Table I)")
    ax.set_xlim(A[0], A[-1])
    ax.set_ylim(T[0], T[-1])
    ax.set_aspect("equal")
    ax.set_xlabel("A [m]")
    ax.set_ylabel("T [s]")
    ax.grid(alpha=0.3)
    ax.set_title("Fig. 16: inscribed circles of the stable regions\n(paper's error map; thin lines: region borders)",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def fig15_16_table1(out: str | os.PathLike[str], n_grid: int = 160,
                    K_values: Sequence[float] | np.ndarray = TABLE_I_STIFFNESSES,
                    fig11_cycles: Cycles | None = None) -> dict[str, Any]:
    """Figs. 15-16 and Table I: analytic stability regions (paper's error map, and the exact
    impact map as contours) on ``n_grid`` x ``n_grid`` points of ``TABLE_I_A_RANGE`` x
    ``TABLE_I_T_RANGE`` (they enclose every region; a circle limited by the grid edge is marked
    as a bound in the table and in ``table_I.npz``), inscribed circles, and the table beside the
    paper's."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    A = np.linspace(*TABLE_I_A_RANGE, n_grid)
    T = np.linspace(*TABLE_I_T_RANGE, n_grid)
    _log(f"Figs. 15/16, Table I: {len(K_values)} analytic {n_grid}x{n_grid} maps (paper error map)")
    tab = operating_point_table(K_values, 0.6, A_values=A, T_values=T, variant="paper")
    tab_s = operating_point_table(K_values, 0.6, A_values=A, T_values=T, variant="saltation")
    fig = draw_fig15(tab["regions"], tab_s["regions"])
    fig.savefig(out / "fig15_stability_regions.png", dpi=120)
    plt.close(fig)
    fig = draw_fig16(tab["regions"], A, T)
    fig.savefig(out / "fig16_inscribed_circles.png", dpi=120)
    plt.close(fig)
    # Table I: analytic P_max/F_max where the Fig. 11 analytic cycle exists, and the exact
    # route (Drake limit cycle) where an orbit exists.
    if fig11_cycles is None:
        fig11_cycles = simulated_cycles(K_values)
    found = [fig11_cycles.get(float(K)) for K in K_values]
    P_sim = np.array([np.nan if o is None else o["P_max"] for o in found])
    F_sim = np.array([np.nan if o is None else o["F_max"] for o in found])
    table = dict(paper=PAPER_TABLE_I, project={k: tab[k] for k in TABLE_I_COLUMNS},
                 project_saltation={k: tab_s[k] for k in TABLE_I_COLUMNS},
                 edges=tab["circle_edge"], edges_saltation=tab_s["circle_edge"], grid=(A, T),
                 P_max_sim=P_sim, F_max_sim=F_sim, zddot_Cmax_fast=tab["zddot_Cmax_fast"])
    md = table_i_markdown(table)
    (out / "table_I.md").write_text(md)
    np.savez(out / "table_I.npz", allow_pickle=True, paper=PAPER_TABLE_I,
             **{f"project_{k}": v for k, v in table["project"].items()},
             **{f"saltation_{k}": v for k, v in table["project_saltation"].items()},
             project_circle_edge=np.array([",".join(e or ()) for e in tab["circle_edge"]]),
             saltation_circle_edge=np.array([",".join(e or ()) for e in tab_s["circle_edge"]]),
             A_range=np.array([A[0], A[-1]]), T_range=np.array([T[0], T[-1]]), n_grid=n_grid,
             P_max_sim=P_sim, F_max_sim=F_sim)
    return dict(table=table, markdown=md, regions=tab["regions"], regions_saltation=tab_s["regions"])


def table_i_markdown(table: Mapping[str, Any]) -> str:
    """Table I of the paper beside the project's, row by row (markdown)."""
    paper = table["paper"]
    proj = table["project"]
    salt = table["project_saltation"]
    lines = ["| K_H | source | A_C [m] | T_C [s] | f_C [Hz] | r_C | zdot_Cmax [m/s] | zddot_Cmax [m/s^2] | P_max [W] | F_max [N] |",
             "|---|---|---|---|---|---|---|---|---|---|"]

    def fmt(v: float) -> str:
        return "n/a" if not np.isfinite(v) else f"{v:.4g}"

    def circle(values: Sequence[float], edge: Sequence[str] | None) -> str:
        """The circle's columns; where the grid edge limits the circle they are a bound of the
        grid, not a result: marked so."""
        cells = [fmt(v) for v in values]
        if edge:
            cells = [f"{c} (grid edge {'/'.join(edge)})" for c in cells]
        return " | ".join(cells)

    edges = table.get("edges") or [None] * len(proj["K_H"])
    edges_s = table.get("edges_saltation") or [None] * len(proj["K_H"])
    for i, row in enumerate(paper):
        lines.append("| " + f"{row[0]:g} | paper | " + " | ".join(fmt(v) for v in row[1:]) + " |")
        if i < len(proj["K_H"]):
            p = [proj[k][i] for k in TABLE_I_COLUMNS[1:7]]
            lines.append(f"| {row[0]:g} | project, paper map (40) | " + circle(p, edges[i])
                         + f" | {fmt(proj['P_max'][i])} / {fmt(table['P_max_sim'][i])} | "
                         f"{fmt(proj['F_max'][i])} / {fmt(table['F_max_sim'][i])} |")
            s = [salt[k][i] for k in TABLE_I_COLUMNS[1:7]]
            lines.append(f"| {row[0]:g} | project, exact impact map | " + circle(s, edges_s[i]) + " | | |")
    lines.append("")
    if "grid" in table:
        A, T = table["grid"]
        lines.append(f"Grid: A in [{A[0]:g}, {A[-1]:g}] m x T in [{T[0]:g}, {T[-1]:g}] s, {A.size} x {T.size} points. "
                     + ("Every circle is inscribed in its stable region (no region reaches the grid's edge)."
                        if not any(edges) and not any(edges_s) else
                        "\"grid edge\": the stable region runs into that edge of the grid, so its circle is limited by "
                        "the grid (a bound of the search range), not inscribed in the region."))
    lines.append("P_max / F_max of the project: analytic cycle (24)-(31) / Drake limit cycle (Poincare route), "
                 "both for the Fig. 11 hand (A = 0.17 m, z0 = 0.6 m, T = 0.52 s); n/a: no such cycle.")
    lines.append("zddot_Cmax follows the paper's column (slow half-wave, A w1^2); the fast half-wave reaches "
                 "A w1 w2 = 4 A w1^2 for p = 4/5. f_C = 1/(p T_C) as in the paper's column.")
    return "\n".join(lines) + "\n"


def fig17(out: str | os.PathLike[str], E_target: float | None = None, K_pair: Sequence[float] = (200.0, 500.0),
          A: float = 0.17) -> dict[str, Any]:
    """Fig. 17: two analytic cycles with the same ball energy and different stiffnesses."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ball = BallParams()
    if E_target is None:
        c = analytic_cycle(ball.with_(K_H=K_pair[0]), FIG11_HAND)
        E_target = ball.m_B * ball.g * c.z_BI[0] + 0.5 * ball.m_B * c.z_BI[1] ** 2
    cycles = same_energy_cycles(E_target, K_pair, A=A)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    data: dict[float, dict[str, Any]] = {}
    for i, (K, cyc) in enumerate(zip(K_pair, cycles)):
        if cyc is None:
            continue
        e = cyc.energy(1501)
        col = f"C{i}"
        ax[0].plot(e["t"], e["z_ball"], color=col, label=f"ball, K_H = {K:g}, T = {cyc.T:.3f} s")
        ax[0].plot(e["t"], e["z_hand"] - ball.r_B, "--", color=col, lw=1, label=f"hand - r_B, K_H = {K:g}")
        ax[1].plot(e["t"], e["E_B"], color=col, label=f"E_B, K_H = {K:g}")
        data[K] = dict(T=cyc.T, t=e["t"], z_ball=e["z_ball"], E_B=e["E_B"])
    ax[0].set_ylabel("z [m]")
    ax[1].set_ylabel("E_B [J]")
    ax[1].set_xlabel("cycle time [s]")
    ax[0].legend(fontsize=7)
    ax[0].set_title(f"Fig. 17: same energy at separation ({E_target:.3f} J), two stiffnesses (A = {A} m)")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "fig17_same_energy.png", dpi=120)
    plt.close(fig)
    np.savez(out / "fig17_same_energy.npz", E_target=E_target, allow_pickle=True,
             **{f"T_{int(K)}": d["T"] for K, d in data.items()})
    return dict(E_target=E_target, cycles=cycles)


def fig19(out: str | os.PathLike[str], eps: float = 1.0, K_H: float = 200.0) -> dict[str, Any]:
    """Fig. 19: epsilon-delta regions (57)-(63) of the observer for the Fig. 11 cycle."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ball = BallParams(K_H=K_H)
    c = analytic_cycle(ball, FIG11_HAND)
    M = observer_error_map(ball.COR, c.t3)
    delta = observer_delta(eps, ball.COR, c.t3)
    phi = np.linspace(0, 2 * np.pi, 721)
    circle = np.stack([np.cos(phi), np.sin(phi)])
    B_III = eps * circle
    E_I = np.linalg.solve(M, B_III)          # border of B_III mapped back to t1 (60)-(61)
    B_I = delta * circle                      # inscribed circle, delta = eps a1 (62)-(63)
    fwd = M @ B_I                             # mapped forward: inside B_III
    fig, ax = plt.subplots(1, 3, figsize=(12, 4))
    ax[0].plot(*B_III, "k")
    ax[0].set_title("B_III (radius eps) at t3")
    ax[1].plot(*E_I, "k", label="E_I: B_III mapped to t1")
    ax[1].plot(*B_I, "b", label=f"B_I, delta = {delta:.3f}")
    ax[1].set_title("t1")
    ax[1].legend(fontsize=7)
    ax[2].plot(*B_III, "k", label="B_III")
    ax[2].fill(*fwd, color="b", alpha=0.3, label="B_I mapped to t3")
    ax[2].set_title("t3")
    ax[2].legend(fontsize=7)
    for a in ax:
        a.set_aspect("equal")
        a.set_xlabel("e_1")
        a.set_ylabel("e_2")
        a.grid(alpha=0.3)
    fig.suptitle(f"Fig. 19: observer epsilon-delta regions, COR = {ball.COR}, t3 = {c.t3:.3f} s", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig19_eps_delta.png", dpi=120)
    plt.close(fig)
    np.savez(out / "fig19_eps_delta.npz", eps=eps, delta=delta, t3=c.t3, M=M)
    return dict(eps=eps, delta=delta, t3=c.t3, max_forward_norm=float(np.max(np.linalg.norm(fwd, axis=0))))


def stability_route_comparison(out: str | os.PathLike[str], K_H: float = 200.0, A: float = 0.17,
                               T_values: Sequence[float] | np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Spectral radius along T (A fixed): paper's error map (45), the exact impact map, and the
    Poincare multipliers of the Drake diagram; where and by how much they disagree."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if T_values is None:
        T_values = np.linspace(0.42, 0.62, 11)
    ball = BallParams(K_H=K_H)
    rows = []
    prev = None
    _log(f"stability routes along T at K_H = {K_H:g}, A = {A:g}")
    for T in T_values:
        hand = HandParams(A=A, z0=0.6, T=float(T))
        row = dict(T=float(T), paper=np.nan, paper_exact_onset=np.nan, saltation=np.nan, poincare=np.nan)
        for key, onset, variant in (("paper", "parabola", "paper"), ("paper_exact_onset", "exact", "paper"),
                                    ("saltation", "exact", "saltation")):
            try:
                row[key] = analytic_cycle(ball, hand, onset=onset).spectral_radius(variant)
            except NoCycleError:
                pass
        kw: dict[str, Any] = {} if prev is None else dict(initial_state=prev.fixed_point, initial_time=prev.section_time)
        res = poincare_eigenvalues(ball, hand, **kw)
        if not res.found and prev is not None:
            res = poincare_eigenvalues(ball, hand)
        if res.found:
            row["poincare"] = res.spectral_radius
            prev = res
        rows.append(row)
    keys = ("paper", "paper_exact_onset", "saltation", "poincare")
    arr = {k: np.array([r[k] for r in rows]) for k in ("T",) + keys}
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(arr["T"], arr["paper"], "o-", label="paper: (45) with (40), parabola onset")
    ax.plot(arr["T"], arr["saltation"], "s-", label="exact impact map, exact onset")
    ax.plot(arr["T"], arr["poincare"], "k+", ms=10, label="Poincare multipliers (exact flow)")
    ax.axhline(1.0, color="0.5", ls=":", label="stability limit (spectral radius 1)")
    cor = ball.COR
    exact = np.concatenate([arr["saltation"], arr["poincare"]])
    at_cor = np.isfinite(exact) & (np.abs(exact - cor) < 1e-6)
    if at_cor.any():   # why the exact routes are flat: a complex pair of a map with det = COR^2
        ax.axhline(cor, color="C1", lw=0.6, ls="--")
        ax.annotate(f"|lambda| = COR = {cor:g} on the exact routes: the period map's Jacobian has\n"
                    f"determinant COR^2 = {cor ** 2:.4g}, so a complex pair of multipliers has |lambda| = COR",
                    xy=(0.02, cor), xycoords=("axes fraction", "data"), xytext=(0, 8), textcoords="offset points",
                    fontsize=8, color="C1", va="bottom")
    ax.set_xlabel("T [s]")
    ax.set_ylabel("spectral radius |lambda|_max")
    ax.set_title(f"Stability routes, K_H = {K_H:g} N/m, A = {A} m, z0 = 0.6 m")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "stability_routes.png", dpi=120)
    plt.close(fig)
    np.savez(out / "stability_routes.npz", allow_pickle=True, **arr)
    return arr


def stability_map_comparison(out: str | os.PathLike[str], K_H: float = 200.0, n: int = 8,
                             A_range: tuple[float, float] = (0.08, 0.32), T_range: tuple[float, float] = (0.32, 0.60),
                             *, journal: str | os.PathLike[str] | None = None, resume: bool = False,
                             executor: Executor | None = None) -> dict[str, Any]:
    """Where the routes disagree in the (A, T) plane: on an n x n grid, the classification
    (no cycle / stable / unstable) by the paper's error map, by the exact impact map, and by
    the Poincare multipliers of the Drake diagram, with the disagreement counts, and the grid
    edges each route's stable region touches (``edges_<route>``: the comparison covers the grid
    only; a region that touches an edge continues beyond it).

    ``journal``: a path where each finished Poincare point is written as it finishes
    (``stability_region``); ``resume=True`` continues an interrupted map with the same
    arguments. ``executor``: any ``concurrent.futures`` executor for the Poincare points."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    A = np.linspace(*A_range, n)
    T = np.linspace(*T_range, n)
    _log(f"route comparison map: {n}x{n} Poincare grid at K_H = {K_H:g}")
    paper = stability_region(K_H, 0.6, A, T, variant="paper")
    exact = stability_region(K_H, 0.6, A, T, variant="saltation", onset="exact")
    poinc = stability_region(K_H, 0.6, A, T, method="poincare", progress=True, journal=journal, resume=resume,
                             executor=executor)

    def cls(reg: StabilityRegion) -> np.ndarray:
        return np.where(~reg.exists, 0, np.where(reg.stable, 1, 2))

    c_p, c_e, c_s = cls(paper), cls(exact), cls(poinc)
    fig, ax = plt.subplots(1, 3, figsize=(13, 4), layout="constrained")
    cmap = plt.matplotlib.colors.ListedColormap(["0.9", "tab:green", "tab:red"])
    for a, c, title in zip(ax, (c_p, c_e, c_s), ("paper: (45) with (40)", "exact impact map", "Poincare (exact flow)")):
        a.pcolormesh(A, T, c, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
        a.set_title(title, fontsize=9)
        a.set_xlabel("A [m]")
        a.set_ylabel("T [s]")
    fig.suptitle(f"K_H = {K_H:g} N/m: grey no cycle, green stable, red unstable", fontsize=9)
    fig.savefig(out / "stability_map_routes.png", dpi=120)
    plt.close(fig)
    both = (c_p > 0) & (c_s > 0)
    summary = dict(
        n_points=int(n * n),
        exists_paper=int((c_p > 0).sum()), exists_exact=int((c_e > 0).sum()), exists_poincare=int((c_s > 0).sum()),
        stability_disagree_paper_vs_poincare=int(((c_p != c_s) & both).sum()),
        stability_disagree_exact_vs_poincare=int(((c_e != c_s) & (c_e > 0) & (c_s > 0)).sum()),
        max_radius_diff_exact_vs_poincare=float(np.nanmax(np.abs(exact.spectral_radius - poinc.spectral_radius)))
        if np.any(np.isfinite(exact.spectral_radius - poinc.spectral_radius)) else np.nan,
        edges_paper=paper.edges, edges_exact=exact.edges, edges_poincare=poinc.edges)
    np.savez(out / "stability_map_routes.npz", A=A, T=T, paper=c_p, exact=c_e, poincare=c_s,
             rho_paper=paper.spectral_radius, rho_exact=exact.spectral_radius, rho_poincare=poinc.spectral_radius)
    return summary


@dataclass(frozen=True)
class DribbleCycleScenario:
    """The cycle analysis of the CLI ``dribble-cycle``: Figs. 11, 13-14 with the Fig. 11 hand,
    the (A, T) maps of Figs. 15-16 and Table I, Fig. 19, and optionally a Poincare-route map.
    The CLI keeps journals of the stiffness sweeps and of the Poincare map in ``--out`` and
    continues them with ``--resume``.

    Attributes:
        grid: points per axis of the (A, T) maps of Figs. 15-16 and Table I, integer >= 10.
        poincare_grid: points per axis of a Poincare-route map compared with the analytic
            routes (about 50-80 ms per point), integer >= 0 (0: skip it).
        fig11_stiffnesses: the hand stiffnesses K_H of Figs. 11, 13-14 [N/m], each > 0.
        table_stiffnesses: the hand stiffnesses K_H of Figs. 15-16 and Table I [N/m], each > 0.
        observer_eps: the observer's error bound epsilon of Fig. 19 [m], > 0.
    """

    grid: int = 160
    poincare_grid: int = 0
    fig11_stiffnesses: tuple[float, ...] = FIG11_STIFFNESSES
    table_stiffnesses: tuple[float, ...] = TABLE_I_STIFFNESSES
    observer_eps: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self)
        require_int("DribbleCycleScenario.grid", self.grid, 10)
        require_int("DribbleCycleScenario.poincare_grid", self.poincare_grid, 0)
        for name in ("fig11_stiffnesses", "table_stiffnesses"):
            values = getattr(self, name)
            if not values or any(not (math.isfinite(k) and k > 0) for k in values):
                raise ValueError(f"DribbleCycleScenario.{name} = {list(values)!r} must be positive stiffnesses [N/m]")
        require_positive("DribbleCycleScenario.observer_eps", self.observer_eps)
