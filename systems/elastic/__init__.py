"""Elastic-joint robots and Elastic Structure Preserving control after Keppler, Lakatos, Ott,
Albu-Schaeffer, "Elastic Structure Preserving (ESP) Control for Compliantly Actuated Robots",
IEEE T-RO 2018.

Modules:
    springs    -- spring characteristics psi, kappa, U_s, psi^-1 (3)-(5), FSJ/BAVS-like springs
    arm        -- ElasticJointArm (1)-(2): MultibodyPlant link side + ElasticTransmission
    link_model -- model terms and their time derivatives (footnote 13)
    esp        -- EspController: ESP (46)-(52), ESP+ (53)-(60), damping design (84)-(87)
    baselines  -- Tomei motor PD, PD+, feedback-linearisation FSF (24)-(28)
    gains      -- 1-DoF gain analysis ESP vs. feedback linearisation (18)-(28), Figs. 5-6
    trajectory -- C^4 desired trajectories with analytic derivatives (Assumption 3)
    hand_stiffness -- closed-loop Cartesian stiffness of ESP/ESP+ at a hand point (K_eff)
"""

from systems.elastic.hand_stiffness import HandStiffness, effective_hand_stiffness  # noqa: E402

__all__ = ["HandStiffness", "effective_hand_stiffness"]
