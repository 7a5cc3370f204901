"""Builders that wire the project's systems into Drake Diagrams, scenario runners, figures and the
CLI (``python -m diagrams --help``), one subpackage per paper::

    dribbling  -- one_dof (Fig. 20), arm (Figs. 32-35), observer_study (Figs. 22-23), figures
                  (Figs. 11, 13-17, 19, Table I), replay (Meshcat HTML)
    esp        -- experiments (impact, tracking, disturbance), single_joint (Sec. III), figures
    catching   -- throw_and_catch, monte_carlo (Table III), examples (Examples 1-2), figures

No LeafSystem is defined here: every system lives in ``systems``.
"""
