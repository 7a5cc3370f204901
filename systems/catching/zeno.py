"""Zeno stability theory of the 1-D bouncing ball with set-valued relative acceleration,
Section III-IV of Schill and Buss, "Robust Ballistic Catching: A Hybrid System Stabilization
Problem", IEEE T-RO 2018, after Or et al. [35].

The relative state is x = [h, nu] (distance and relative velocity), the flow
xdot = [nu, -gamma] with gamma(t) in [gamma_min, gamma_max], 0 < gamma_min <= gamma_max (19),
and Newtonian restitution nu+ = -rho nu- with rho in [0, 1) at h = 0 (3)-(8).

    uzas_holds            (20)  rho^2 < gamma_min / gamma_max
    p, kappa, W, lyapunov (21)  V = kappa nu + sqrt(W), W = nu^2 / (2 p(nu)) + h
    lyapunov_rate         <grad V, f> for a given gamma; flow_decrease_bound (23) -kappa gamma_min
    rebound_bound         (24)  maximal rebound height after (h', nu')
    zeno_time_max         (27)-(28) maximal Zeno time
    robust_initial_velocity (30) nominal initial relative velocity

All functions take scalars or numpy arrays (broadcast) and validate rho in [0, 1) and
0 < gamma_min <= gamma_max, raising ``ValueError`` naming the argument.
"""
from __future__ import annotations

import numpy as np


def _check(rho, gamma_min, gamma_max):
    rho = np.asarray(rho, dtype=float)
    gmin = np.asarray(gamma_min, dtype=float)
    gmax = np.asarray(gamma_max, dtype=float)
    for name, v in (("rho", rho), ("gamma_min", gmin), ("gamma_max", gmax)):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} = {v!r} must be finite")
    if np.any((rho < 0) | (rho >= 1)):
        raise ValueError(f"rho = {rho!r} is outside the valid range [0, 1)")
    if np.any(gmin <= 0):
        raise ValueError(f"gamma_min = {gmin!r} must be > 0 (0 < gamma_min <= gamma_max)")
    if np.any(gmax < gmin):
        raise ValueError(f"gamma_max = {gmax!r} must be >= gamma_min = {gmin!r}")
    return rho, gmin, gmax


def _out(x):
    x = np.asarray(x)
    return x.item() if x.ndim == 0 else x


def uzas_holds(rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> bool | np.ndarray:
    """Theorem 1, (20): uniform Zeno asymptotic stability iff rho^2 < gamma_min / gamma_max."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    return _out(rho * rho < gmin / gmax)


def p(nu: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """p(nu) of (21): gamma_max for nu <= 0, gamma_min for nu > 0 (the most unstable pattern)."""
    nu = np.asarray(nu, dtype=float)
    return _out(np.where(nu <= 0, np.asarray(gamma_max, float), np.asarray(gamma_min, float)))


def kappa(rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """kappa of (21); positive exactly when (20) holds."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    return _out((1 / np.sqrt(2 * gmax) - rho / np.sqrt(2 * gmin)) / (1 + rho))


def W(h: float | np.ndarray, nu: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """W(x) = nu^2 / (2 p(nu)) + h of (21)."""
    h = np.asarray(h, dtype=float)
    nu = np.asarray(nu, dtype=float)
    return _out(nu * nu / (2 * np.asarray(p(nu, gamma_min, gamma_max))) + h)


def lyapunov(h: float | np.ndarray, nu: float | np.ndarray, rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """V(x) = kappa nu + sqrt(W(x)) of (21); continuous, V(g(x)) = V(x) on the jump set (22)."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    k = np.asarray(kappa(rho, gmin, gmax))
    return _out(k * np.asarray(nu, float) + np.sqrt(np.asarray(W(h, nu, gmin, gmax))))


def lyapunov_rate(h: float | np.ndarray, nu: float | np.ndarray, gamma: float | np.ndarray, rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """<grad V, f> along the flow f = [nu, -gamma]; <= -kappa gamma_min (23) for gamma in the bounds."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    h = np.asarray(h, float)
    nu = np.asarray(nu, float)
    gamma = np.asarray(gamma, float)
    pp = np.asarray(p(nu, gmin, gmax))
    w = np.asarray(W(h, nu, gmin, gmax))
    dW = nu - nu / pp * gamma            # dW/dh * nu + dW/dnu * (-gamma)
    k = np.asarray(kappa(rho, gmin, gmax))
    return _out(-k * gamma + dW / (2 * np.sqrt(w)))


def flow_decrease_bound(rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """The right-hand side -kappa gamma_min of (23)."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    return _out(-np.asarray(kappa(rho, gmin, gmax)) * gmin)


def rebound_bound(h: float | np.ndarray, nu: float | np.ndarray, rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """Corollary 1, (24): maximal rebound height after the state (h', nu')."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    h = np.asarray(h, float)
    nu = np.asarray(nu, float)
    rising = h + nu * nu / (2 * gmin)
    falling = np.maximum(h, rho * rho * (nu * nu + 2 * gmax * h) / (2 * gmin))
    return _out(np.where(nu >= 0, rising, falling))


def _beta_sigma_delta(rho, gmin, gmax):
    delta = gmax / gmin
    beta = 2 * rho * (1 + rho) / (1 - rho * rho * delta)
    sigma = np.sqrt(1 + 2 * beta + delta * beta * beta)
    return beta, sigma, delta


def zeno_time_max(h: float | np.ndarray, nu: float | np.ndarray, rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray) -> float | np.ndarray:
    """Theorem 2, (27)-(28): maximal Zeno time from the state (h', nu') (requires (20))."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    if not np.all(np.asarray(uzas_holds(rho, gmin, gmax))):
        raise ValueError("zeno_time_max needs the UZAS condition (20) rho^2 < gamma_min / gamma_max")
    h = np.asarray(h, float)
    nu = np.asarray(nu, float)
    if np.any(h < 0):
        raise ValueError(f"h = {h!r} must be >= 0 (flow set (5))")
    beta, sigma, delta = _beta_sigma_delta(rho, gmin, gmax)
    U_max = np.sqrt(nu * nu + 2 * gmax * h)
    U_min = np.sqrt(nu * nu + 2 * gmin * h)
    with np.errstate(divide="ignore"):    # rho = 0: sigma = 1, nu_c = -inf (the first case always)
        nu_c = -np.sqrt(2 * gmin * h / (sigma * sigma - 1))
    z1 = (nu + sigma * U_min) / gmin
    z2 = (nu + U_max * (1 + beta * delta)) / gmax
    return _out(np.where(nu >= nu_c, z1, z2))


def robust_initial_velocity(rho: float | np.ndarray, gamma_min: float | np.ndarray, gamma_max: float | np.ndarray, Z_max: float | np.ndarray) -> float | np.ndarray:
    """Corollary 2, (30): x2_rob(0) = -gamma_min Z_max / (2 beta + delta beta^2)."""
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    Z = np.asarray(Z_max, float)
    if np.any(Z <= 0) or not np.all(np.isfinite(Z)):
        raise ValueError(f"Z_max = {Z!r} must be > 0")
    if not np.all(np.asarray(uzas_holds(rho, gmin, gmax))):
        raise ValueError("robust_initial_velocity needs the UZAS condition (20)")
    beta, sigma, delta = _beta_sigma_delta(rho, gmin, gmax)
    with np.errstate(divide="ignore"):
        return _out(np.where(beta > 0, -gmin * Z / (2 * beta + delta * beta * beta), -np.inf))


def most_unstable_flow(h: float | np.ndarray, nu: float | np.ndarray, t_end: float, rho: float | np.ndarray, gamma_min: float | np.ndarray,
                       gamma_max: float | np.ndarray, *, max_bounces: int = 200) -> tuple:
    """State [h, nu] at time ``t_end`` and the Zeno time under the most unstable acceleration
    gamma = p(nu) (Fig. 6: gamma_min while rising, gamma_max while falling), in closed form:
    rise to the apex h + nu^2/(2 gamma_min), fall to the impact speed sqrt(2 gamma_max h_apex),
    bounce with rho. Vectorised over (h, nu). Returns (h(t_end), nu(t_end), zeno_time) with
    zeno_time the Zeno time where the flow reaches it by ``t_end``, inf where ``t_end`` comes
    first. After ``max_bounces`` impacts the rest is the geometric series of this pattern (each
    cycle lasts v (1/gamma_min + 1/sqrt(gamma_min gamma_max)) and multiplies the speed v by
    rho sqrt(gamma_max / gamma_min) < 1 under (20)): exact, not an estimate. Raises
    ``ValueError`` when the bounces run out with (20) false (no Zeno point) or before a
    ``t_end`` that precedes the Zeno time (the state there would need more bounces).
    Cross-checked against the simulated ``RelativeBouncingBall`` in the tests.
    """
    rho, gmin, gmax = _check(rho, gamma_min, gamma_max)
    h = np.array(h, dtype=float, copy=True)
    nu = np.array(nu, dtype=float, copy=True)
    h, nu = np.broadcast_arrays(h, nu)
    h, nu = h.copy(), nu.copy()
    if np.any(h < 0):
        raise ValueError(f"h = {h!r} must be >= 0")
    t = np.zeros(h.shape)
    t_end = float(t_end)
    zeno = np.full(h.shape, np.inf)
    done = np.zeros(h.shape, bool)
    for _ in range(max_bounces):
        active = ~done
        if not np.any(active):
            break
        # rising part (nu > 0) at gamma_min up to the apex
        t_up = np.where(nu > 0, nu / gmin, 0.0)
        h_ap = h + np.where(nu > 0, nu * nu / (2 * gmin), 0.0)
        # falling part from the apex (or from the current downward state) at gamma_max
        v0 = np.where(nu > 0, 0.0, nu)                      # downward speed at the start of the fall
        h0 = np.where(nu > 0, h_ap, h)
        t_fall = (v0 + np.sqrt(v0 * v0 + 2 * gmax * h0)) / gmax
        v_imp = np.sqrt(v0 * v0 + 2 * gmax * h0)
        t_cycle = t_up + t_fall
        ends = active & (t + t_cycle >= t_end)
        # state at t_end inside this cycle
        s = t_end - t
        rising_now = ends & (s < t_up)
        sr = np.where(rising_now, s, 0.0)
        h_r = h + nu * sr - 0.5 * gmin * sr * sr
        v_r = nu - gmin * sr
        sf = np.where(ends & ~rising_now, s - t_up, 0.0)
        h_f = h0 + v0 * sf - 0.5 * gmax * sf * sf
        v_f = v0 - gmax * sf
        h = np.where(rising_now, h_r, np.where(ends, np.maximum(h_f, 0.0), h))
        nu = np.where(rising_now, v_r, np.where(ends, v_f, nu))
        done |= ends
        # impact and next cycle for the others
        cont = active & ~ends
        t = np.where(cont, t + t_cycle, t)
        v_plus = rho * v_imp
        settled = cont & (v_plus <= 1e-12)
        zeno = np.where(settled, t, zeno)
        h = np.where(cont, 0.0, h)
        nu = np.where(cont, np.where(settled, 0.0, v_plus), nu)
        done |= settled
    # Points still bouncing at max_bounces: geometric tail of the most unstable pattern,
    # each cycle lasting v (1/gmin + 1/sqrt(gmin gmax)) and the speed shrinking by
    # rho sqrt(gmax/gmin) per cycle (< 1 under (20)).
    left = ~done
    if np.any(left):
        q = np.broadcast_to(rho * np.sqrt(gmax / gmin), h.shape)
        if np.any(left & (q >= 1.0)):
            raise ValueError(f"most_unstable_flow: still bouncing after max_bounces = {max_bounces} impacts and "
                             "(20) rho^2 < gamma_min / gamma_max fails: the ball does not come to rest")
        tail = nu * (1 / gmin + 1 / np.sqrt(gmin * gmax)) / (1 - q)
        zeno = np.where(left, t + tail, zeno)
        over = left & (t + tail <= t_end)
        if np.any(left & ~over):
            raise ValueError(f"most_unstable_flow: t_end = {t_end!r} comes after max_bounces = {max_bounces} "
                             "impacts and before the Zeno time: raise max_bounces")
        h = np.where(over, 0.0, h)
        nu = np.where(over, 0.0, nu)
    return _out(h), _out(nu), _out(zeno)
