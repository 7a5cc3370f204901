"""Joint-space motions of the catcher as piecewise segments, and the closed-form segment used
when P2 and P4 of Schill and Buss (T-RO 2018) must be re-planned in flight.

The phase programs (43) (``systems.catching.phases``, DirectCollocation) take around a second,
longer than the flight after a re-estimate leaves. In flight the project therefore re-plans the
rest of P2 and the P4 as *corrections* of the active (feasible) motion: the active segment plus
a quintic per joint that moves its boundary state by the change the new P3 asks for, matching
position, velocity and acceleration at both ends of the correction (``corrected_segment``).
The result is checked over its whole duration (``check_segment``: exact for the speeds, refined dense
samples for the rest) against the same limits as (43): torque |tau_i| <= tau_max_i through the
inverse dynamics (35), speed |qdot_i| <= qdot_max, power tau_i qdot_i <= P_max and, for P4, the
pressing constraint hddot <= -gamma_min of the ball resting at q3(t_f). A segment that violates
a limit is refused, never clipped.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.trajectories import PiecewisePolynomial

from systems.catching.phases import relative_normal_acceleration
from systems.catching.robot import CatchingRobot
from systems.catching.settings import CatchSettings
from systems.common.validation import check_fields, real_array, require_choice, require_positive


def quintic_coefficients(x0: ArrayLike, v0: ArrayLike, a0: ArrayLike, x1: ArrayLike, v1: ArrayLike, a1: ArrayLike,
                         T: float) -> np.ndarray:
    """Coefficients c (6 x n) of x(s) = sum_k c_k s^k, s in [0, T], with x, xdot, xddot equal to
    (x0, v0, a0) at s = 0 and (x1, v1, a1) at s = T (per component)."""
    T = require_positive("T", T)
    x0, v0, a0, x1, v1, a1 = (np.asarray(a, float) for a in (x0, v0, a0, x1, v1, a1))
    d = x1 - (x0 + v0 * T + 0.5 * a0 * T * T)
    dv = v1 - (v0 + a0 * T)
    da = a1 - a0
    c3 = (10 * d - 4 * dv * T + 0.5 * da * T * T) / T ** 3
    c4 = (-15 * d + 7 * dv * T - da * T * T) / T ** 4
    c5 = (6 * d - 3 * dv * T + 0.5 * da * T * T) / T ** 5
    return np.stack([x0, v0, 0.5 * a0, c3, c4, c5])


def quintic_eval(c: np.ndarray, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, xdot, xddot) of the quintic ``c`` (6 x n) at s: arrays (n,) for a scalar s, (n, m)
    for m sample points."""
    s = np.asarray(s, float)
    scalar = s.ndim == 0
    s = np.atleast_1d(s)
    k = np.arange(6)[:, None]
    P = s[None, :] ** k                                       # s^k
    D1 = k * np.vstack([np.zeros_like(s), P[:-1]])            # k s^(k-1)
    D2 = k * (k - 1) * np.vstack([np.zeros((2, s.size)), P[:-2]])  # k (k-1) s^(k-2)
    x, v, a = c.T @ P, c.T @ D1, c.T @ D2
    return (x[:, 0], v[:, 0], a[:, 0]) if scalar else (x, v, a)


#: What ``Segment.data`` holds per kind: "quintic" a 6 x 2 coefficient array, "corrected" (base
#: with ``.state``, time shift, 6 x 2 quintic), "trajectory" a ``PiecewisePolynomial`` of q.
SEGMENT_KINDS = ("quintic", "corrected", "trajectory")


@dataclass(frozen=True)
class Segment:
    """One piece of a joint motion on [t0, t1] (catching time), evaluated by ``state(t)`` ->
    (q, qdot, qddot), each (2,)."""

    t0: float
    t1: float
    kind: str
    data: object   # by kind: the 6 x n quintic, (base, shift, quintic) or a PiecewisePolynomial of q

    def __post_init__(self):
        check_fields(self)
        require_choice("Segment.kind", self.kind, SEGMENT_KINDS)
        if not self.t1 >= self.t0:
            raise ValueError(f"Segment.t1 = {self.t1!r} must be >= Segment.t0 = {self.t0!r}")
        d = self.data
        if self.kind == "quintic":
            c = real_array("Segment.data", d)
            if c.ndim != 2 or c.shape[0] != 6 or not np.all(np.isfinite(c)):
                raise ValueError(f"Segment.data = {d!r} must be a finite 6 x n quintic coefficient array")
        elif self.kind == "corrected":
            if not (isinstance(d, tuple) and len(d) == 3 and hasattr(d[0], "state")):
                raise ValueError(f"Segment.data = {d!r} must be (base with .state, time shift, 6 x n quintic)")
        elif not (hasattr(d, "start_time") and hasattr(d, "end_time")):
            raise ValueError(f"Segment.data = {d!r} must be a PiecewisePolynomial of q")

    def __deepcopy__(self, memo):
        return self   # immutable (its arrays are never written): copies of a state may share it

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        data: Any = self.data   # its type follows kind (see the field)
        if self.kind == "quintic":
            return quintic_eval(data, t - self.t0)
        if self.kind == "corrected":  # (base with .state, time shift, quintic c): base(t - shift) + c(t - t0)
            base, shift, c = data
            q, qd, qdd = base.state(t - shift)
            dq, dqd, dqdd = quintic_eval(c, t - self.t0)
            return q + dq, qd + dqd, qdd + dqdd
        if self.kind == "trajectory":   # a PiecewisePolynomial of q (times relative to t0)
            s = float(np.clip(t - self.t0, data.start_time(), data.end_time()))
            return (data.value(s).ravel(), data.EvalDerivative(s, 1).ravel(),
                    data.EvalDerivative(s, 2).ravel())
        raise ValueError(f"unknown segment kind {self.kind!r}")

    def breaks(self) -> np.ndarray:
        """The times in [t0, t1] where the motion's polynomial pieces meet (both ends included)."""
        data: Any = self.data
        if self.kind == "quintic":
            inner = np.array([])
        elif self.kind == "corrected":
            base, shift, _ = data
            inner = base.breaks() + shift
        elif self.kind == "trajectory":
            inner = self.t0 + np.asarray(data.get_segment_times()) - data.start_time()
        else:
            raise ValueError(f"unknown segment kind {self.kind!r}")
        inner = inner[(inner > self.t0) & (inner < self.t1)]
        return np.unique(np.concatenate([[self.t0], inner, [self.t1]]))


@dataclass(frozen=True)
class JointPath:
    """Consecutive segments; before the first its start state is held, after the last its end
    position with zero velocity."""

    segments: tuple[Segment, ...]

    def __deepcopy__(self, memo):
        return self   # immutable, like its segments

    def __post_init__(self):
        check_fields(self)
        segs = self.segments
        if not segs:
            raise ValueError("JointPath.segments = () must hold at least one segment")
        for a, b in zip(segs[:-1], segs[1:]):
            if abs(a.t1 - b.t0) > 1e-9:
                raise ValueError(f"JointPath.segments must be consecutive: one ends at {a.t1}, the next starts at {b.t0}")

    @property
    def t_end(self) -> float:
        return self.segments[-1].t1

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qdot, qddot) at catching time ``t``."""
        segs = self.segments
        if t < segs[0].t0:
            q, _, _ = segs[0].state(segs[0].t0)
            return q, np.zeros(2), np.zeros(2)
        for seg in segs:
            if t <= seg.t1:
                return seg.state(t)
        q, _, _ = segs[-1].state(segs[-1].t1)
        return q, np.zeros(2), np.zeros(2)

    def breaks(self) -> np.ndarray:
        """The times where the polynomial pieces of the segments meet (``Segment.breaks``)."""
        return np.unique(np.concatenate([seg.breaks() for seg in self.segments]))

    def until(self, t: float) -> tuple:
        """The segments up to ``t``, the last one cut at ``t``."""
        out = []
        for seg in self.segments:
            if seg.t0 >= t:
                break
            out.append(Segment(seg.t0, min(seg.t1, t), seg.kind, seg.data))
        return tuple(out)


def trajectory_segment(traj: PiecewisePolynomial, t0: float) -> Segment:
    """A segment following the q-trajectory ``traj`` (its own time from 0) from catching time t0."""
    return Segment(float(t0), float(t0 + traj.end_time() - traj.start_time()), "trajectory", traj)


def check_motion(robot: CatchingRobot, settings: CatchSettings, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *,
                 gamma_min: float | None = None,
                 q3: float = 0.0) -> list:
    """The limits of (43) violated by the sampled motion (names with the excess); [] if none.
    ``check_segment`` checks a whole segment between its samples too."""
    return _violations(_excesses(robot, settings, np.asarray(q, float), np.asarray(qd, float),
                                 np.asarray(qdd, float), gamma_min, q3, reduce=True))


def _excesses(robot, settings, q, qd, qdd, gamma_min, q3, reduce: bool):
    """Excess of each limit of (43) over the samples (2, m): {name: (m,) array} (or its max)."""
    tau = robot.inverse_dynamics(q, qd, qdd)
    tmax = np.asarray(settings.tau_max, float)[:, None]
    ex = {"torque": np.max(np.abs(tau) - tmax, axis=0),
          "speed": np.max(np.abs(qd) - settings.qdot_max, axis=0),
          "power": np.max(tau * qd - settings.P_max, axis=0)}
    if gamma_min is not None:
        ex["normal acceleration"] = relative_normal_acceleration(robot, q, qd, qdd, q3=q3, r=settings.r,
                                                                 g=settings.g) + gamma_min
    return {k: float(np.max(v)) for k, v in ex.items()} if reduce else ex


def _violations(excess: dict) -> list:
    return [f"{k}: max {v:.3g}" for k, v in excess.items() if v > 1e-6]


#: Degree of the joint motion on each piece of a segment: cubic Hermite splines (the phases and
#: P3) plus quintic corrections.
PIECE_DEGREE = 5


def _piece_polynomials(seg, a: float, b: float, depth: int = 0) -> list:
    """q of ``seg`` on [a, b] as Chebyshev series in x = (2 t - a - b) / (b - a), one per piece:
    [(a, b, coefficients (2, 6))]. The piece is interpolated at 6 Chebyshev points, which is exact
    for the degree-5 pieces of a joint path; the interpolant is verified against the segment's
    own position, velocity and acceleration at three more points, and a piece that does not
    agree (a breakpoint the segment did not report) is split in halves (``ValueError`` after 12
    halvings: not a piecewise polynomial motion)."""
    n = PIECE_DEGREE + 1
    x = np.concatenate([np.cos(np.pi * (np.arange(n) + 0.5) / n), [-0.77, 0.13, 0.91]])
    states = [seg.state(float(0.5 * (a + b) + 0.5 * (b - a) * xk)) for xk in x]
    Q, Qd, Qdd = (np.array([st[k] for st in states]).T for k in range(3))       # (2, 9) each
    coef = np.polynomial.chebyshev.chebfit(x[:n], Q[:, :n].T, PIECE_DEGREE).T    # (2, 6)
    got = _cheb_state(coef, x[n:], b - a)
    ok = all(np.max(np.abs(g - w[:, n:])) <= 1e-7 * (1.0 + np.max(np.abs(w))) for g, w in zip(got, (Q, Qd, Qdd)))
    if ok:
        return [(a, b, coef)]
    if depth >= 12:
        raise ValueError(f"the segment is not piecewise polynomial of degree {PIECE_DEGREE} on [{a}, {b}]")
    m = 0.5 * (a + b)
    return _piece_polynomials(seg, a, m, depth + 1) + _piece_polynomials(seg, m, b, depth + 1)


def _cheb_state(coef, x, width: float):
    """(q, qdot, qddot), each (2, m), of the Chebyshev series ``coef`` (2, 6) at local x in [-1, 1]."""
    C = np.polynomial.chebyshev
    c = coef.T
    return (C.chebval(x, c), C.chebval(x, C.chebder(c, 1)) * (2.0 / width),
            C.chebval(x, C.chebder(c, 2)) * (2.0 / width) ** 2)


def check_segment(robot: CatchingRobot, settings: CatchSettings, seg: Segment, *, gamma_min: float | None = None,
                  q3: float = 0.0,
                  samples_per_piece: int = 16, refine: int = 40) -> tuple:
    """The limits of (43) checked over the whole of ``seg`` (a ``Segment``), not at samples.

    Each polynomial piece (``Segment.breaks``) is recovered exactly (``_piece_polynomials``). The
    speed limit is checked exactly: |qdot_i| is largest at a piece end or at a real root of
    qddot_i (a cubic) inside it. Torque, power and the pressing bound are smooth functions of
    (q, qdot, qddot) without closed-form extremes: each is sampled at ``samples_per_piece``
    points per piece and every sampled local maximum is refined by ``refine`` golden-section
    steps in its bracket (to 0.618^40 = 4e-9 of it). Returns ``(violated, excess)``: the
    violated limits as names with the excess (like ``check_motion``) and the largest excess of
    each limit (<= 0 within the limits)."""
    C = np.polynomial.chebyshev
    pieces = []
    br = seg.breaks()
    for a, b in zip(br[:-1], br[1:]):
        if b - a > 1e-12:
            pieces += _piece_polynomials(seg, float(a), float(b))
    width = np.array([b - a for a, b, _ in pieces])
    P0 = np.stack([c for _, _, c in pieces])                                   # (n, 2, 6)
    P1 = np.moveaxis(C.chebder(P0, 1, axis=2), 0, 0) * (2.0 / width)[:, None, None]
    P2 = C.chebder(P0, 2, axis=2) * ((2.0 / width) ** 2)[:, None, None]

    # speed: exact, from the real roots of qddot on each piece
    speed = -np.inf
    for k in range(len(pieces)):
        ends = [-1.0, 1.0]
        for i in range(2):
            if np.any(P2[k, i]):
                ends += [float(z.real) for z in np.atleast_1d(C.chebroots(P2[k, i]))
                       if abs(z.imag) < 1e-9 and -1.0 < z.real < 1.0]
        speed = max(speed, float(np.max(np.abs(C.chebval(np.array(ends), P1[k].T)))))
    speed -= settings.qdot_max

    def values(idx, x):
        """The excesses other than speed at local x of the pieces idx (both (m,))."""
        T = C.chebvander(x, PIECE_DEGREE)
        q = np.einsum("mik,mk->im", P0[idx], T)
        qd = np.einsum("mik,mk->im", P1[idx], T[:, :-1])
        qdd = np.einsum("mik,mk->im", P2[idx], T[:, :-2])
        ex = _excesses(robot, settings, q, qd, qdd, gamma_min, q3, reduce=False)
        ex.pop("speed")
        return ex

    # the others: dense samples, every sampled local maximum refined by golden section
    n, m = len(pieces), int(samples_per_piece)
    xs = np.linspace(-1.0, 1.0, m)
    ex = values(np.repeat(np.arange(n), m), np.tile(xs, n))
    names = list(ex)
    kl: list[np.ndarray] = []
    jl: list[np.ndarray] = []
    fl: list[np.ndarray] = []
    for fi, name in enumerate(names):
        F = ex[name].reshape(n, m)
        left = np.concatenate([np.full((n, 1), -np.inf), F[:, :-1]], axis=1)
        right = np.concatenate([F[:, 1:], np.full((n, 1), -np.inf)], axis=1)
        kf, jf = np.nonzero((F >= left) & (F >= right))
        kl.append(kf)
        jl.append(jf)
        fl.append(np.full(kf.size, fi))
    kk, jj, ff = (np.concatenate(v) for v in (kl, jl, fl))
    pick = np.arange(kk.size)

    def f_at(x):
        v = values(kk, x)
        return np.stack([v[name] for name in names])[ff, pick]

    invphi = (np.sqrt(5.0) - 1.0) / 2.0
    lo, hi = xs[np.maximum(jj - 1, 0)], xs[np.minimum(jj + 1, m - 1)]
    c, d = hi - invphi * (hi - lo), lo + invphi * (hi - lo)
    fc, fd = f_at(c), f_at(d)
    for _ in range(int(refine)):
        go_left = fc > fd                                   # the maximum lies in [lo, d]
        lo, hi = np.where(go_left, lo, c), np.where(go_left, d, hi)
        new = np.where(go_left, hi - invphi * (hi - lo), lo + invphi * (hi - lo))
        f_new = f_at(new)
        c, d, fc, fd = (np.where(go_left, new, d), np.where(go_left, c, new),
                        np.where(go_left, f_new, fd), np.where(go_left, fc, f_new))
    top = np.maximum(fc, fd)
    excess = {"torque": None, "speed": speed, "power": None}
    for fi, name in enumerate(names):
        excess[name] = float(max(np.max(ex[name]), np.max(top[ff == fi], initial=-np.inf)))
    return _violations(excess), excess


def corrected_segment(robot: CatchingRobot, settings: CatchSettings, base: Segment | JointPath, t0: float, t1: float,
                      *, start_offset: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
                      end_offset: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None, shift: float = 0.0,
                      gamma_min: float | None = None, q3: float = 0.0) -> tuple[Segment | None, list[str]]:
    """``base`` (a ``Segment`` or ``JointPath``) shifted by ``shift`` in time, plus the quintic
    that takes the offset (dq, dqdot, dqddot) from ``start_offset`` at t0 to ``end_offset`` at t1
    (zeros when None): a re-planned segment that stays close to a feasible one when its boundary
    states change a little. Returns ``(Segment, violated)``: the limits of (43) it violates
    anywhere on [t0, t1] (``check_segment``), [] if none."""
    if not t1 > t0:
        return None, [f"no time left: t0 = {t0:.4f} s >= t1 = {t1:.4f} s"]
    zero = (np.zeros(2), np.zeros(2), np.zeros(2))
    (x0, v0, a0), (x1, v1, a1) = start_offset or zero, end_offset or zero
    c = quintic_coefficients(x0, v0, a0, x1, v1, a1, t1 - t0)
    seg = Segment(float(t0), float(t1), "corrected", (base, float(shift), c))
    violated, _ = check_segment(robot, settings, seg, gamma_min=gamma_min, q3=q3)
    return seg, violated


def polynomial_eval(c: np.ndarray, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, xdot, xddot) of the polynomial x(s) = sum_k c_k s^k of any degree (``c``: (K, n)) at
    the sample points s: arrays (n, m) (``quintic_eval`` for K = 6)."""
    s = np.atleast_1d(np.asarray(s, float))
    k = np.arange(c.shape[0])[:, None]
    P = s[None, :] ** k
    D1 = k * np.vstack([np.zeros_like(s), P[:-1]])
    D2 = k * (k - 1) * np.vstack([np.zeros((2, s.size)), P[:-2]])
    return c.T @ P, c.T @ D1, c.T @ D2
