"""Controllers of the compliant arm: Cartesian impedance control (88) of Haddadin et al. (T-RO 2018)."""
from systems.control.impedance import CartesianImpedanceController, ImpedanceParams, pose_vector

__all__ = ["CartesianImpedanceController", "ImpedanceParams", "pose_vector"]
