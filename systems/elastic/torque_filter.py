"""The estimated external torque as ESP+ reads it: a per-joint first-order low-pass whose corners
follow the stated joint-torque noise and the motors' torque limits.

Why. ESP+ with a known tau_ext (``EspController(external_torque_input=True)``, footnote 13 of
Keppler et al., T-RO 2018, relaxed) takes tau_ext into the model's link acceleration qddot =
M^-1 (psi(theta - q) + tau_ext - C qdot - g), and from there into ndot (39)-(40), etadot and
thetaddot (44): u is (at most quadratic, so locally) linear in tau_ext, u = u_0 + G tau_ext
(``EspController.external_torque_gain``). On the HASy-like arm the forearm rotation has a link
inertia of 1e-3 kg m^2 behind a 4 Nm motor: G_55 = -86 Nm/Nm at the dribbling posture, against
-5 ... -15 on the shoulder, upper-arm and elbow joints with their 65 Nm motors. White joint-torque noise of
0.05 Nm through the momentum observer (residual noise std 0.05 sqrt(0.091) = 0.015 Nm at
K_O = 200 1/s) then puts 1.3 Nm of noise (std) on joint 5's motor torque, a third of its limit.

Design (noise budget). Channel k of the estimate (joint k's tau_ext) passes

    y_k = a_k y_{k-1} + (1 - a_k) x_k          (x: the estimate, one sample per period h)

with the largest a_k in [0, 1) (a_k = 0: the estimate itself) such that channel k's noise alone
puts at most ``budget`` times the torque limit into every motor torque:
|G_jk| sigma_k sqrt(V(a_k)) <= budget L_j for all j, V(a) the variance gain from white noise on
the measured joint torque through the momentum observer (``momentum_residual_impulse``) and the
filter (``filtered_variance_gain``). A stated noise of 0 gives a_k = 0 on every channel: the
filter is then not built at all (``noise_budget_poles`` returns zeros and the diagram connects
the estimate directly).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from systems.common.validation import require_int, require_positive, require_range, require_vector

#: Default noise budget [1]: the std of the motor-torque noise each filtered channel may cause, as
#: a share of the motor's torque limit (5 %: a 3-sigma excursion uses 15 % of the limit).
NOISE_BUDGET = 0.05


def momentum_residual_impulse(k_O: float, period: float, n_samples: int = 4000) -> np.ndarray:
    """Impulse response of the momentum observer's residual to a unit noise sample on the measured
    joint torque (``JointTorqueWrenchEstimator``, trapezoidal update: r_{k+1} (1 + c) = r_k (1 - c)
    - c (n_k + n_{k+1}), c = K_O h / 2): a, a (1 + b), a (1 + b) b, ... with a = c / (1 + c),
    b = (1 - c) / (1 + c) (sign dropped); its squared sum is ``residual_noise_gain`` = c / (1 + c)."""
    c = 0.5 * require_positive("k_O", k_O) * require_positive("period", period)
    n = require_int("n_samples", n_samples, 2)
    a, b = c / (1.0 + c), (1.0 - c) / (1.0 + c)
    out = np.empty(n)
    out[0] = a
    out[1:] = a * (1.0 + b) * b ** np.arange(n - 1)
    return out


def filtered_variance_gain(impulse: np.ndarray, a: float) -> float:
    """Variance gain of white noise through ``impulse`` and then y_k = a y_{k-1} + (1 - a) x_k:
    the squared sum of the cascade's impulse response (truncated where ``impulse`` ends)."""
    a = require_range("a", a, 0.0, 1.0, hi_open=True)
    h = np.asarray(impulse, float)
    if a == 0.0:
        return float(h @ h)
    f = (1.0 - a) * a ** np.arange(h.size)
    y = np.convolve(h, f)[: h.size]
    # the tail beyond the window decays as a geometric series of ratio max(a, b)
    return float(y @ y)


def noise_budget_poles(gain: ArrayLike, noise_std: ArrayLike, torque_limits: ArrayLike, *, k_O: float,
                       period: float, budget: float = NOISE_BUDGET) -> np.ndarray:
    """The poles a (n) of ``ExternalTorqueFilter`` for the motor-torque sensitivity ``gain`` G =
    du/dtau_ext (n x n, ``EspController.external_torque_gain``), the white noise std per joint
    of the measured joint torques ``noise_std`` [Nm] (scalar or n), the motors' ``torque_limits``
    [Nm] (n) and the momentum observer's K_O [1/s] and period [s]: for channel k the smallest
    a_k (the least lag) with max_j |G_jk| sigma_k sqrt(V(a_k)) / L_j <= ``budget`` (module
    docstring), found by bisection on the monotone V; 0 where the observer's own noise is within
    the budget, sigma_k = 0 or every limit it reaches is infinite."""
    G = np.asarray(gain, float)
    n = G.shape[0]
    if G.shape != (n, n) or not np.all(np.isfinite(G)):
        raise ValueError(f"gain must be a finite square matrix; got shape {G.shape}")
    sig = np.broadcast_to(np.asarray(noise_std, float), (n,))
    if not np.all(np.isfinite(sig)) or np.any(sig < 0):
        raise ValueError(f"noise_std = {noise_std!r} must be finite and >= 0 (scalar or {n} values)")
    L = require_vector("torque_limits", torque_limits, n, 0.0, None, lo_open=True, allow_inf=True)
    beta = require_range("budget", budget, 0.0, None, lo_open=True)
    imp = momentum_residual_impulse(k_O, period)
    v0 = filtered_variance_gain(imp, 0.0)
    poles = np.zeros(n)
    for k in range(n):
        worst = float(np.max(np.abs(G[:, k]) / L)) * float(sig[k])   # std of u_j / L_j per unit sqrt(V)
        if worst == 0.0:
            continue
        v_max = (beta / worst) ** 2
        if v0 <= v_max:
            continue
        lo, hi = 0.0, 1.0 - 1e-9
        if filtered_variance_gain(imp, hi) > v_max:
            raise ValueError(f"noise_std[{k}] = {sig[k]!r} Nm: no filter pole below 1 keeps the motor-torque noise "
                             f"within budget = {beta!r} of the torque limits")
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if filtered_variance_gain(imp, mid) > v_max:
                lo = mid
            else:
                hi = mid
        poles[k] = hi
    return poles


def pole_corner(a: ArrayLike, period: float) -> np.ndarray:
    """The corner [rad/s] -ln(a) / h of each pole a (inf for a = 0: no filter)."""
    a = np.asarray(a, float)
    with np.errstate(divide="ignore"):
        return np.where(a > 0.0, -np.log(np.where(a > 0.0, a, 1.0)) / period, np.inf)


class ExternalTorqueFilter(LeafSystem):
    """Per-channel first-order low-pass of a sampled estimate (module docstring).

    .. pydrake_system::

        name: ExternalTorqueFilter
        input_ports:
        - tau_ext_estimate
        output_ports:
        - tau_ext_filtered

    Input ``tau_ext_estimate`` (n), a signal held over each period (the momentum observer's
    output). Output ``tau_ext_filtered`` (n) = a s + (1 - a) x with x the input and s the
    filtered value of the last sample (discrete state, zeros at the start like the observer's
    residual), i.e. the filter's value for the present sample: direct feedthrough from the
    input; channels with a = 0 pass the input unchanged. The update at each period stores it.

    Args:
        poles: a (n), each in [0, 1) (``noise_budget_poles``).
        period: sampling period [s] (the observer's and ESP+'s, 1 ms).
    """

    def __init__(self, poles: ArrayLike, period: float = 1e-3) -> None:
        super().__init__()
        a = np.asarray(poles, float).ravel()
        if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0.0) or np.any(a >= 1.0):
            raise ValueError(f"poles = {poles!r} must be one or more values in [0, 1)")
        self.poles = a
        self.period = require_positive("period", period)
        n = a.size
        self._in = self.DeclareVectorInputPort("tau_ext_estimate", n)
        self._s = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self.DeclareVectorOutputPort("tau_ext_filtered", n, self._calc,
                                     prerequisites_of_calc={self.xd_ticket(), self._in.ticket()})

    def _value(self, context: Context) -> np.ndarray:
        s = context.get_discrete_state(self._s).get_value()
        return self.poles * s + (1.0 - self.poles) * np.asarray(self._in.Eval(context), float)

    def _calc(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._value(context))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        discrete_state.get_mutable_value(self._s)[:] = self._value(context)
