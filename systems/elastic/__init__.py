"""Elastic-joint robots and Elastic Structure Preserving control after Keppler, Lakatos, Ott,
Albu-Schaeffer, "Elastic Structure Preserving (ESP) Control for Compliantly Actuated Robots",
IEEE T-RO 2018.

Modules:
    springs  -- spring characteristics psi, kappa, U_s, psi^-1 (eqs. 3-5, Fig. 1)
    trajectory -- C^4 desired trajectories with analytic derivatives (Assumption 3)
    gains    -- 1-DoF gain analysis ESP vs. feedback linearisation (eqs. 18-28, Figs. 5-6)

In progress (issue 3): the elastic-joint arm, ESP/ESP+ controllers, baselines, experiments.
"""
