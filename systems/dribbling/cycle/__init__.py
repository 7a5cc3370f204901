"""Limit-cycle theory of 1-DoF elastic dribbling, Sections III and V-B of Haddadin et al.
(T-RO 2018). This package's ``__init__`` is the public facade; each module holds one subject::

    energy            energy_terms: E_B, E_S, W_S, P_S along a trajectory (46)-(49)
    error_map         partial maps (35), (40), (43), (44), their product (45), the exact
                      (saltation) impact matrix
    analytic          analytic_cycle: the approximate analytic periodic solution (24)-(31)
                      (AnalyticCycle, NoCycleError), vectorised over grids
    poincare          poincare_eigenvalues, limit_cycle: the exact route, shooting on the
                      period map of the Drake diagram
    stability         stability_region (Fig. 15), inscribed_circle (Fig. 16)
    operating_points  cycle_energy, peak_power_curve (Figs. 11, 13, 14), same_energy_cycles
                      (Fig. 17), operating_point_table (Table I)
    fitting           fit_hand_model: the human-dribbling fit (Section V-B, Table II)

Imports run one way: energy, error_map <- analytic <- poincare <- stability <- operating_points;
fitting stands alone.
"""
from systems.dribbling.cycle.analytic import CONDITIONS, AnalyticCycle, NoCycleError, analytic_cycle, parabola_fit
from systems.dribbling.cycle.energy import energy_terms
from systems.dribbling.cycle.fitting import FitResult, fit_hand_model
from systems.dribbling.cycle.operating_points import (
    PAPER_TABLE_I,
    TABLE_I_COLUMNS,
    cycle_energy,
    operating_point_table,
    peak_power_curve,
    same_energy_cycles,
)
from systems.dribbling.cycle.poincare import PoincareResult, limit_cycle, poincare_eigenvalues
from systems.dribbling.cycle.stability import Circle, StabilityRegion, inscribed_circle, stability_region

__all__ = [
    "AnalyticCycle", "NoCycleError", "CONDITIONS", "analytic_cycle", "parabola_fit",
    "poincare_eigenvalues", "limit_cycle", "PoincareResult", "stability_region", "StabilityRegion",
    "inscribed_circle", "Circle", "operating_point_table", "PAPER_TABLE_I", "TABLE_I_COLUMNS",
    "energy_terms", "cycle_energy", "peak_power_curve", "same_energy_cycles", "fit_hand_model", "FitResult",
]
