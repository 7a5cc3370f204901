"""LeafSystems and the theory that belongs to them, grouped by subject.

Subpackages:
    dribbling  -- hybrid dribbling ball, elastic hand, ball observers, cycle theory
                  (Haddadin et al., T-RO 2018).
"""
