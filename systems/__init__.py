"""LeafSystems and the theory that belongs to them, grouped by subject.

Subpackages::

    common     -- validation, pose layout, 3-vector helpers, model loading, simulator and solver
                  settings shared by all
    dribbling  -- hybrid dribbling balls, elastic hand, ball observers, cycle theory
                  (Haddadin et al., T-RO 2018)
    elastic    -- elastic-joint arm, ESP/ESP+ and baseline controllers (Keppler et al., T-RO 2018)
    sensing    -- wrist force/torque sensor, acceleration observer, contact wrench estimator
                  (Haddadin et al., Sec. IV-D)
    control    -- Cartesian impedance control (88) (Haddadin et al.)
    catching   -- Zeno theory, relative ball, ballistic path, catch planning (Schill and Buss,
                  T-RO 2018)

Module ``disturbances``: pulses and acceleration patterns shared by diagrams and tests.
"""
