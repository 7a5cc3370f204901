"""Elastic transmission characteristics psi(phi) = dU_s/dphi, Keppler et al., "Elastic Structure
Preserving (ESP) Control for Compliantly Actuated Robots", IEEE T-RO 2018, eqs. (3)-(5).

Every characteristic is one joint's spring: a scalar C^4 potential U_s(phi) (phi = theta - q,
motor minus link angle, rad), the torque psi(phi) = U_s'(phi) (3), the local stiffness
kappa(phi) = psi'(phi) (5) and its derivatives, and a numerical inverse psi^-1 (Newton with
bisection safeguard, bounded iterations, convergence check). Assumption 1 (U_s strongly convex
and positive definite) is enforced by the constructors: the parameters must guarantee
kappa(phi) >= c > 0 for all phi and psi(0) = 0.

Characteristics
    LinearSpring(K)                     psi = K phi.
    ProgressiveSpring(k0, tau_c, phi_c)  psi = k0 phi + tau_c sinh(phi / phi_c): stiffening
                                         (kappa = k0 + tau_c/phi_c cosh(phi/phi_c) >= k0 + tau_c/phi_c).
    floating_spring_joint(sigma)        FSJ-like progressive spring (shoulder/elbow joints of the
                                         DLR Hand Arm System, Fig. 1(b)) with stiffness setting
                                         sigma in [0, 10] deg.
    bavs_joint(sigma)                   BAVS-like antagonistic spring (forearm rotation, Fig. 1(c)),
                                         co-contraction sigma in [0, 10] deg.

The paper shows the DLR curves only as plots and gives no formulas. The FSJ and BAVS models
here reproduce their documented shape and ranges, not measured data: progressive, symmetric
characteristics whose local stiffness grows with deflection and with sigma; FSJ local stiffness
40 Nm/rad at zero deflection for sigma = 0 (the paper's K_min of joint 1) rising to about
840 Nm/rad (near K_max = 900) at the 65 Nm torque limit for sigma = 10 deg; BAVS stiffness of
a few Nm/rad with its 4 Nm limit reached at roughly 0.18-0.34 rad. Parameters are in the
factory functions.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from systems.common.validation import check_fields, require_positive, require_range


def _progressive_derivatives(phi, k0, tau_c, phi_c, order: int) -> list:
    """[psi, psi', ..., psi^(order)] of psi = k0 phi + tau_c sinh(phi / phi_c) (vectorised)."""
    phi = np.asarray(phi, dtype=float)
    s = phi / phi_c
    sh, ch = np.sinh(s), np.cosh(s)
    out = [k0 * phi + tau_c * sh]
    for k in range(1, order + 1):
        out.append(tau_c / phi_c**k * (ch if k % 2 == 1 else sh) + (k0 if k == 1 else 0.0))
    return out


def _progressive_potential(phi, k0, tau_c, phi_c):
    phi = np.asarray(phi, dtype=float)
    return 0.5 * k0 * phi * phi + tau_c * phi_c * (np.cosh(phi / phi_c) - 1.0)


class SpringInverseError(ValueError):
    """psi^-1 did not converge within its iteration bound (never returned as a value)."""


class SpringCharacteristic:
    """Base class of a scalar, odd, strongly convex elastic characteristic (Assumption 1).

    Subclasses implement ``derivatives(phi, order)`` returning the list
    ``[psi, psi', psi'', ..., psi^(order)]`` (``psi' = kappa``) and ``potential(phi)``; both
    vectorise over numpy arrays.
    """

    @property
    def min_stiffness(self) -> float:  # pragma: no cover - abstract
        """The lower bound c of the local stiffness, (4)."""
        raise NotImplementedError

    def derivatives(self, phi: ArrayLike, order: int = 1) -> list:  # pragma: no cover - abstract
        raise NotImplementedError

    def potential(self, phi: ArrayLike) -> float | np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    # Convenience accessors ---------------------------------------------------------------
    def torque(self, phi: ArrayLike) -> float | np.ndarray:
        """psi(phi) (3) [Nm]."""
        return self.derivatives(phi, 0)[0]

    def stiffness(self, phi: ArrayLike) -> float | np.ndarray:
        """kappa(phi) = dpsi/dphi (5) [Nm/rad]."""
        return self.derivatives(phi, 1)[1]

    def __call__(self, phi: ArrayLike) -> float | np.ndarray:
        return self.torque(phi)

    def inverse(self, tau: ArrayLike, *, tol: float = 1e-10, max_iter: int = 100) -> float | np.ndarray:
        """phi = psi^-1(tau) by safeguarded Newton (rtsafe: bisection whenever the Newton step
        leaves the bracket or does not halve the previous step).

        Converged when |psi(phi) - tau| <= tol (1 + |tau|) or the step is below round-off;
        raises ``SpringInverseError`` otherwise after ``max_iter`` iterations (an unconverged
        value is never returned)."""
        tau_arr = np.asarray(tau, dtype=float)
        if not np.all(np.isfinite(tau_arr)):
            raise ValueError(f"tau = {tau!r} must be finite")
        c = self.min_stiffness
        # Bracket: |psi(phi)| >= c |phi| for an odd strongly convex characteristic.
        hi = np.abs(tau_arr) / c + 1e-12
        lo = -hi
        x = np.clip(tau_arr / self.stiffness(0.0), lo, hi)
        dx_old = hi - lo
        done = np.zeros(np.shape(x), dtype=bool)
        for _ in range(max_iter):
            f, df = self.derivatives(x, 1)[:2]
            r = f - tau_arr
            done = done | (np.abs(r) <= tol * (1.0 + np.abs(tau_arr)))
            if np.all(done):
                return x if tau_arr.ndim else float(x)
            lo = np.where(r < 0, x, lo)
            hi = np.where(r > 0, x, hi)
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                step = r / df
                xn = x - step
            bisect = (xn <= lo) | (xn >= hi) | ~np.isfinite(xn) | (np.abs(2 * step) > np.abs(dx_old))
            xn = np.where(bisect, 0.5 * (lo + hi), xn)
            dx_old = np.where(done, dx_old, np.abs(xn - x))
            tiny = np.abs(xn - x) <= 4 * np.finfo(float).eps * (1.0 + np.abs(x))
            done = done | tiny
            x = np.where(done, x, xn)
        f = self.torque(x)
        resid = float(np.max(np.abs(np.asarray(f) - tau_arr)))
        raise SpringInverseError(
            f"psi^-1 did not converge in {max_iter} iterations (max residual {resid:.3e} Nm)")


@dataclass(frozen=True)
class LinearSpring(SpringCharacteristic):
    """psi(phi) = K phi, U_s = K phi^2 / 2; K > 0 [Nm/rad]."""

    K: float

    def __post_init__(self):
        check_fields(self)
        require_positive("LinearSpring.K", self.K)

    @property
    def min_stiffness(self) -> float:
        return float(self.K)

    def derivatives(self, phi: ArrayLike, order: int = 1) -> list:
        phi = np.asarray(phi, dtype=float)
        out = [self.K * phi, self.K + 0.0 * phi]
        out += [0.0 * phi] * max(0, order - 1)
        return out[: order + 1]

    def potential(self, phi: ArrayLike) -> float | np.ndarray:
        phi = np.asarray(phi, dtype=float)
        return 0.5 * self.K * phi * phi

    def inverse(self, tau: ArrayLike, *, tol: float = 1e-10, max_iter: int = 100) -> float | np.ndarray:
        tau_arr = np.asarray(tau, dtype=float)
        if not np.all(np.isfinite(tau_arr)):
            raise ValueError(f"tau = {tau!r} must be finite")
        x = tau_arr / self.K
        return x if tau_arr.ndim else float(x)


@dataclass(frozen=True)
class ProgressiveSpring(SpringCharacteristic):
    """psi(phi) = k0 phi + tau_c sinh(phi / phi_c): a C^infinity progressive characteristic.

    U_s = k0 phi^2/2 + tau_c phi_c (cosh(phi/phi_c) - 1);
    kappa = k0 + (tau_c/phi_c) cosh(phi/phi_c) >= k0 + tau_c/phi_c > 0.

    Attributes:
        k0: linear part [Nm/rad], >= 0.
        tau_c: amplitude of the stiffening part [Nm], >= 0 (k0 + tau_c > 0).
        phi_c: deflection scale of the stiffening [rad], > 0.
    """

    k0: float
    tau_c: float
    phi_c: float

    def __post_init__(self):
        check_fields(self)
        require_range("ProgressiveSpring.k0", self.k0, 0.0, None)
        require_range("ProgressiveSpring.tau_c", self.tau_c, 0.0, None)
        require_positive("ProgressiveSpring.phi_c", self.phi_c)
        if self.min_stiffness <= 0.0:
            raise ValueError(
                f"ProgressiveSpring(k0={self.k0}, tau_c={self.tau_c}) is not strongly convex: "
                f"the minimum stiffness k0 + tau_c/phi_c must be > 0 (Assumption 1)")

    @property
    def min_stiffness(self) -> float:
        return float(self.k0 + self.tau_c / self.phi_c)

    def derivatives(self, phi: ArrayLike, order: int = 1) -> list:
        return _progressive_derivatives(phi, self.k0, self.tau_c, self.phi_c, order)

    def potential(self, phi: ArrayLike) -> float | np.ndarray:
        return _progressive_potential(phi, self.k0, self.tau_c, self.phi_c)


#: A variable-stiffness spring family: the springs of every joint at the stiffness setting sigma [deg]
#: (e.g. ``systems.elastic.arm.hasy_springs``).
SpringFamily = Callable[[float], Sequence[SpringCharacteristic]]

#: Torque limits of the DLR Hand Arm System motors (Sec. VII-B).
FSJ_TORQUE_LIMIT = 65.0
BAVS_TORQUE_LIMIT = 4.0
SIGMA_RANGE_DEG = (0.0, 10.0)


def floating_spring_joint(sigma_deg: float) -> ProgressiveSpring:
    """FSJ-like characteristic for stiffness setting ``sigma_deg`` in [0, 10] deg.

    Zero-deflection stiffness kappa(0) = 40 + 26 sigma Nm/rad (40 ... 300 Nm/rad); at the
    65 Nm torque limit the local stiffness is about 500 Nm/rad (sigma = 0, deflection 0.44 rad)
    to 840 Nm/rad (sigma = 10 deg, 0.14 rad), within the paper's 40 ... 900 Nm/rad range of
    joint 1 (parameters fitted to these targets, not to measured curves).
    """
    s = require_range("sigma_deg", sigma_deg, *SIGMA_RANGE_DEG)
    k_zero = 40.0 + 26.0 * s
    phi_c = 0.12 - 0.006 * s          # stiffening sets in earlier for stiffer settings
    tau_c = 3.0 + 0.4 * s             # Nm
    k0 = k_zero - tau_c / phi_c
    return ProgressiveSpring(k0=k0, tau_c=tau_c, phi_c=phi_c)


def bavs_joint(sigma_deg: float) -> ProgressiveSpring:
    """BAVS-like antagonistic characteristic for co-contraction ``sigma_deg`` in [0, 10] deg.

    Two pre-tensioned exponential springs pulling against each other,
    psi = tau_b (exp((sigma' + phi)/x_b) - exp((sigma' - phi)/x_b))
        = 2 tau_b exp(sigma'/x_b) sinh(phi/x_b),
    i.e. a ``ProgressiveSpring`` with k0 = 0 whose stiffness grows with co-contraction sigma'.
    kappa(0) = 4 ... 16 Nm/rad over sigma.
    """
    s = require_range("sigma_deg", sigma_deg, *SIGMA_RANGE_DEG)
    x_b = 0.12  # rad
    k_zero = 4.0 * math.exp(math.log(4.0) * s / 10.0)  # 4 .. 16 Nm/rad
    return ProgressiveSpring(k0=0.0, tau_c=k_zero * x_b, phi_c=x_b)


class SpringSet:
    """The n springs of an arm evaluated together (vectorised over joints).

    Linear and progressive characteristics share the form k0 phi + tau_c sinh(phi / phi_c)
    (a linear spring is k0 = K, tau_c = 0), so one set of arrays serves all joints.
    ``derivatives(phi, order)`` returns arrays of shape (order + 1, n); ``inverse(tau)`` is the
    joint-wise psi^-1 (safeguarded Newton, bounded, raises ``SpringInverseError``).

    Immutable: its arrays are read-only and its attributes cannot be rebound, so one instance can
    be shared between contexts and simulations (``family_spring_set`` caches them per setting).
    """

    def __init__(self, springs: Iterable[SpringCharacteristic]) -> None:
        springs = tuple(springs)
        if not springs:
            raise ValueError("SpringSet needs at least one spring")
        k0: list[float] = []
        tc: list[float] = []
        pc: list[float] = []
        for i, s in enumerate(springs):
            if isinstance(s, LinearSpring):
                k0.append(s.K)
                tc.append(0.0)
                pc.append(1.0)
            elif isinstance(s, ProgressiveSpring):
                k0.append(s.k0)
                tc.append(s.tau_c)
                pc.append(s.phi_c)
            else:
                raise ValueError(f"springs[{i}] = {s!r}: SpringSet supports LinearSpring and ProgressiveSpring")
        self.springs = springs
        self.n = len(springs)
        self._k0, self._tc, self._pc = np.array(k0), np.array(tc), np.array(pc)
        self._tc1 = self._tc / self._pc           # kappa = k0 + tc1 cosh(s), s = phi / phi_c
        self._tc2 = self._tc / self._pc**2        # kappa' = tc2 sinh(s)
        self.min_stiffness = self._k0 + self._tc / self._pc
        self.is_linear = bool(np.all(self._tc == 0.0))
        #: sup over phi and the joints of |kappa'(phi)| / kappa(phi) [1/rad]: tau_c sinh / phi_c^2
        #: over k0 + tau_c cosh / phi_c is below 1 / phi_c (k0 >= 0), 0 for a linear spring; a step
        #: d in phi changes every kappa by at most the factor exp(d * this)
        self.max_relative_stiffness_slope = float(max((1.0 / p if t > 0 else 0.0) for t, p in zip(tc, pc)))
        # per joint (k0, tau_c, phi_c, tau_c / phi_c) as Python floats for the scalar psi^-1
        self._scalar = tuple(zip(k0, tc, pc, (float(x) for x in self._tc1)))
        for a in (self._k0, self._tc, self._pc, self._tc1, self._tc2, self.min_stiffness):
            a.flags.writeable = False
        object.__setattr__(self, "_frozen", True)

    def __setattr__(self, name, value):
        if getattr(self, "_frozen", False):
            raise AttributeError(f"SpringSet is immutable (cannot set {name!r})")
        object.__setattr__(self, name, value)

    def derivatives(self, phi: ArrayLike, order: int = 1) -> np.ndarray:
        return np.array(_progressive_derivatives(phi, self._k0, self._tc, self._pc, order))

    def torque(self, phi: np.ndarray) -> np.ndarray:
        """psi(phi) (3)."""
        return self._k0 * phi + self._tc * np.sinh(phi / self._pc)

    def stiffness(self, phi: np.ndarray) -> np.ndarray:
        """kappa(phi) (5)."""
        return self._tc1 * np.cosh(phi / self._pc) + self._k0

    def torque_stiffness(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """psi, kappa = psi', kappa' = psi'' (3), (5) at phi: the rows of ``derivatives(phi, 2)``
        as three arrays, without building the stacked array."""
        s = phi / self._pc
        sh = np.sinh(s)
        return self._k0 * phi + self._tc * sh, self._tc1 * np.cosh(s) + self._k0, self._tc2 * sh

    def potential(self, phi: ArrayLike) -> np.ndarray:
        return _progressive_potential(phi, self._k0, self._tc, self._pc)

    def inverse(self, tau: ArrayLike, *, tol: float = 1e-10, max_iter: int = 50,
                guess: ArrayLike | None = None) -> np.ndarray:
        """Joint-wise psi^-1 by Newton on |tau| (psi is odd). The upper bound
        b = min(|tau|/k0, phi_c asinh(|tau|/tau_c)) >= |phi*| holds because both terms of psi are
        odd and increasing; on [0, b] psi is convex, so Newton from any start in [0, b] reaches
        [|phi*|, b] after at most one step (the tangent lies below psi) and then decreases
        monotonically to the root. The start is b, or ``guess`` (e.g. the previous solution,
        clipped to [0, b] on the side of tau); iterates are clipped to b. Once converged one more
        Newton step is taken, so the result is the root to round-off for any start. Raises
        ``SpringInverseError`` if |psi(phi) - tau| > tol (1 + |tau|) after ``max_iter`` iterations.
        Scalar math per joint: for n ~ 5 it is several times cheaper than numpy on arrays."""
        return self._inverse(tau, guess, tol, max_iter)[0]

    def inverse_and_stiffness(self, tau: ArrayLike, guess: ArrayLike | None, *, tol: float = 1e-10,
                              max_iter: int = 50) -> tuple[np.ndarray, np.ndarray, float]:
        """(phi = ``inverse(tau, guess=guess)``, kappa(phi), max |phi - guess|) in one scalar pass:
        the step and the next stiffness of a fixed-point iteration over phi."""
        return self._inverse(tau, guess, tol, max_iter, True)

    def _inverse(self, tau, guess, tol, max_iter, with_stiffness=False):
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.n,):
            raise ValueError(f"tau must be {self.n} finite values; got {tau!r}")
        taus = tau.tolist()
        guesses = [None] * self.n if guess is None else np.asarray(guess, float).tolist()
        out, kappa, step = [], [], 0.0
        sinh, cosh, copysign = math.sinh, math.cosh, math.copysign
        for t, x0, (k0, tc, pc, tc1) in zip(taus, guesses, self._scalar):
            if not math.isfinite(t):
                raise ValueError(f"tau must be {self.n} finite values; got {tau!r}")
            a = abs(t)
            b = min(a / k0 if k0 > 0 else math.inf, pc * math.asinh(a / tc) if tc > 0 else math.inf)
            x = b if x0 is None else min(max(x0 if t >= 0.0 else -x0, 0.0), b)
            lim = tol * (1.0 + a)
            for _ in range(max_iter):
                s = x / pc
                f = k0 * x + tc * sinh(s) - a
                x_new = min(x - f / (k0 + tc1 * cosh(s)), b)
                if abs(f) <= lim:
                    x = x_new   # one more (quadratic) step: the root to round-off, whatever the start
                    break
                x = x_new
            else:
                raise SpringInverseError(f"psi^-1 did not converge in {max_iter} iterations "
                                         f"(residual {abs(f):.3e} Nm)")
            x = copysign(x, t)
            out.append(x)
            if with_stiffness:
                kappa.append(tc1 * cosh(x / pc) + k0)
                d = abs(x - x0) if x0 is not None else math.inf
                if not d <= step:   # (a NaN propagates)
                    step = d
        if with_stiffness:
            return np.array(out), np.array(kappa), step
        return np.array(out), None, None


def family_spring_set(family: SpringFamily, sigma_deg: float) -> SpringSet:
    """``SpringSet(family(sigma_deg))`` for a spring family (a function sigma_deg -> springs, e.g.
    ``systems.elastic.arm.hasy_springs``), cached per (family, float(sigma_deg)).

    The cache cannot change a result: the value is a pure function of the key (-0.0 is read as
    0.0, so equal keys mean equal arguments) and the ``SpringSet`` is immutable, so a hit returns
    what a fresh construction would; callbacks of different contexts and simulations may share
    it, and the call order only decides which call builds it."""
    return _family_spring_set(family, float(sigma_deg) + 0.0)


@functools.lru_cache(maxsize=4096)
def _family_spring_set(family, sigma_deg: float) -> SpringSet:
    return SpringSet(family(sigma_deg))
