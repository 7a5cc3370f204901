"""Elastic Structure Preserving control, ESP (46)-(52) and ESP+ (53)-(60), Keppler et al.
(T-RO 2018), for an ``ElasticJointArm`` with joint-wise springs psi.

Coordinate transformation (38)-(44). With n(t, qt, qtdot) = g - D qtdot + M qddot_d + C qdot_d
(39) (the printed M qdot_d is read as M qddot_d: only then do (1) and (37) agree),

    psi(eta - qt) = psi(theta - q) - n                                         (38)
    etadot = qtdot + kappa(eta - qt)^-1 (kappa(theta - q)(thetadot - qdot) - ndot)   (40)-(41)
    A = kappa(theta - q)^-1 kappa(eta - qt)        (89; diagonal for joint-wise springs)
    thetaddot = A etaddot + [Adot etadot + adot], where the bracket, thetaddot at etaddot = 0, is
      qddot + (kappa'(e)(etadot - qtdot)^2 - kappa(e) qtddot + nddot - kappa'(phi) phidot^2) / kappa(phi)
    with e = eta - qt, phi = theta - q (derivative of theta = q + psi^-1(psi(e) + n)).

ESP (46)-(51):  u = B (Adot etadot + adot) + psi(phi) - B A B^-1 (psi(e) + K_D etadot + K_P eta)
                gives B etaddot + psi(e) = -K_D etadot - K_P eta                        (52)
ESP+ (56)-(59): u = B adot + psi(phi) - A^-T (psi(e) + K_D etadot + K_P eta)
                gives B_eta etaddot + C_eta etadot + psi(e) = -K_D etadot - K_P eta     (60)
For diagonal B and A, B A B^-1 = A. For linear springs A = I, Adot = 0 and both are the law
of Fig. 9, u = B (qddot_d + K^-1 nddot) + n - K_D etadot - K_P eta with
eta = theta - q_d - K^-1 n (``_linear_law``, used to cross-check the general path).

eta is found from (38) by fixed-point iteration over the damping matrix D(q, eta) (with a
constant D a single step is exact), each iteration one Newton step of psi (psi^-1 itself for
large steps), stopped on a bound of the error left (``EspController._solve_eta``), followed by
Newton on the whole relation where the iteration does not contract (large tracking velocities on
soft stiffening springs, e.g. after a ball impact), psi^-1 by monotone Newton; all have bounded
iteration counts and raise ``EtaSolverError`` instead of returning an unconverged value. The
discrete controller starts each tick from eta + period etadot of the last.

Damping (84)-(87), ``ModalDamping(xi_D=0.5, xi_KD=0.7)``: with M = L L^T and the generalised
eigen-decomposition of kappa(e) with respect to M, D = 2 Q^T D_xi Lambda^(1/2) Q, i.e.
D = 2 xi_D L (L^-1 kappa L^-T)^(1/2) L^T; K_D the same with the motor inertia (B for ESP,
B_eta = A^T B A for ESP+) and the stiffness kappa(e) + K_P. As in Remark 5 the terms with Ddot
and Dddot are neglected. ``ConstantDamping(D, K_D)`` gives the exact structure of the theory.

Model-based derivatives (footnote 13): qddot, qdddot, n, ndot, nddot come from
``systems.elastic.link_model.LinkModel`` (AutoDiffXd for first derivatives; see there).
The controller assumes tau_ext = 0 and the paper's model (1)-(2): joint damping and motor
friction of the plant are unmodelled.

Inputs ``link_state`` (2n), ``motor_state`` (2n), ``desired_trajectory`` (5n: q_d ... q_d^(4));
output ``motor_torque`` (n). Discrete with period ``period`` (1 ms, zero-order hold), or
continuous (output computed at every evaluation) with ``period=0`` for analyses.

State lives in the context. The law ``EspController.compute`` is a pure function of its
arguments: the springs come from its ``sigma`` argument (the ``stiffness_setting`` input's value,
read in every callback, discrete and continuous) or are the arm's own, and the warm start of (38)
is the discrete state [eta, etadot]. Nothing on the controller changes after construction; the
scratch plant contexts of ``LinkModel`` are set in full before every read (see there), and the
spring sets per setting come from ``systems.elastic.springs.family_spring_set`` (immutable
values, a cache that cannot change a result).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common import small_linalg
from systems.common.validation import check_fields, real_array, require_positive, require_range
from systems.elastic.baselines import spd_matrix
from systems.elastic.link_model import LinkModel
from systems.elastic.springs import SpringSet, family_spring_set

if TYPE_CHECKING:
    from systems.elastic.arm import ElasticJointArm

#: K_P of the experiments, Sec. VII-B.
PAPER_K_P = (1000.0, 900.0, 750.0, 750.0, 750.0)
VARIANTS = ("esp", "esp+")


class EtaSolverError(RuntimeError):
    """The implicit relation (38) was not solved to tolerance within the iteration bound."""


@dataclass(frozen=True)
class ModalDamping:
    """Modal damping design (84)-(87).

    Attributes:
        xi_D: damping factor [1] of the link-side damping D (modes of the spring stiffness kappa(e)
            with the link inertia M), in [0, 1] (paper: 0.5).
        xi_KD: damping factor [1] of K_D (modes of kappa(e) + K_P with the motor inertia), in
            [0, 1] (paper: 0.7).
    """

    xi_D: float = 0.5
    xi_KD: float = 0.7

    def __post_init__(self):
        check_fields(self)
        require_range("ModalDamping.xi_D", self.xi_D, 0.0, 1.0)
        require_range("ModalDamping.xi_KD", self.xi_KD, 0.0, 1.0)


def _spd_any(name: str, value) -> np.ndarray:
    """``value`` (positive scalar, positive vector or SPD matrix, of any size) as an SPD matrix."""
    a = real_array(name, value)
    if a.ndim <= 1:
        a = np.diag(np.atleast_1d(a))
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
        raise ValueError(f"{name} = {value!r} must be a positive scalar or vector, or a square SPD matrix")
    return spd_matrix(name, a, a.shape[0])


@dataclass(frozen=True)
class ConstantDamping:
    """Constant link damping D and motor damping K_D (symmetric positive definite)."""

    D: object
    K_D: object

    def __post_init__(self):
        for name in ("D", "K_D"):
            _spd_any(f"ConstantDamping.{name}", getattr(self, name))


@dataclass
class EspTerms:
    """Quantities of one controller evaluation (for analyses and tests)."""

    u: np.ndarray
    eta: np.ndarray
    etadot: np.ndarray
    qtilde: np.ndarray
    qtildedot: np.ndarray
    A: np.ndarray
    D: np.ndarray
    K_D: np.ndarray
    n: np.ndarray
    ndot: np.ndarray
    nddot: np.ndarray
    qddot: np.ndarray
    qdddot: np.ndarray
    iterations: int
    extra: dict = field(default_factory=dict)


def _checked(name: str, value, n: int) -> np.ndarray:
    v = np.asarray(value, dtype=float).ravel()
    # v @ v is finite exactly when every entry is (or it overflows: refused as well)
    if v.size != n or not math.isfinite(v @ v):
        raise ValueError(f"{name} must be {n} finite values; got {np.shape(value)}")
    return v


def _checked_inputs(n: int, q, qdot, theta, thetadot, desired):
    """q, qdot, theta, thetadot (n each) and desired (5 n, as (5, n)) as float arrays; one sum of
    squares checks them all (finite exactly when every entry is), the names for the message."""
    vs = [np.asarray(x, dtype=float).ravel() for x in (q, qdot, theta, thetadot, desired)]
    if [v.size for v in vs] == [n, n, n, n, 5 * n]:
        x = np.concatenate(vs)
        if math.isfinite(x @ x):
            return vs[0], vs[1], vs[2], vs[3], vs[4].reshape(5, n)
    for name, v in zip(("q", "qdot", "theta", "thetadot"), (q, qdot, theta, thetadot)):
        _checked(name, v, n)
    des = np.asarray(desired, float)
    raise ValueError(f"desired must hold 5 x {n} finite values [q_d, ..., q_d^(4)]; got shape {des.shape}")


def sqrtm_spd(S: np.ndarray) -> np.ndarray:
    lam, V = np.linalg.eigh(0.5 * (S + S.T))
    return (V * np.sqrt(np.maximum(lam, 0.0))) @ V.T


def modal_damping_matrix(mass: np.ndarray, stiffness: np.ndarray, xi: float) -> np.ndarray:
    """2 xi L (L^-1 K L^-T)^(1/2) L^T with mass = L L^T: damping xi in every mode of (mass, K)
    (84)-(87)."""
    L = np.linalg.cholesky(mass)
    Li = np.linalg.inv(L)
    return 2.0 * xi * L @ sqrtm_spd(Li @ stiffness @ Li.T) @ L.T


def modal_damping_diagonal_stiffness(L: np.ndarray, L_inv: np.ndarray, kappa: np.ndarray, xi: float) -> np.ndarray:
    """``modal_damping_matrix(L L^T, diag(kappa), xi)`` for a given Cholesky factor L of the mass
    and its inverse (one factorisation per tick serves every fixed-point iteration of (38)):
    with L^-1 diag(kappa) L^-T = V Lambda V^T (eigh reads the lower triangle) and W = L V,
    D = 2 xi W Lambda^(1/2) W^T."""
    W, r, _ = modal_factors(L, (2.0 * xi) * L_inv, kappa)
    return (W * r) @ W.T


def modal_factors(L: np.ndarray, L_inv_scaled: np.ndarray,
                  kappa: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(W, r, V) of ``modal_damping_diagonal_stiffness`` with ``L_inv_scaled`` = 2 xi L^-1:
    (2 xi)^2 L^-1 diag(kappa) L^-T = V diag(r^2) V^T, W = L V, and D = W diag(r) W^T, so that
    D x = W (r * (W^T x)) costs two matrix-vector products instead of forming D."""
    lam, V = small_linalg.eigh((L_inv_scaled * kappa) @ L_inv_scaled.T)
    return L @ V, np.sqrt(np.maximum(lam, 0.0)), V


def modal_damping_change(W: np.ndarray, r: np.ndarray, V: np.ndarray, L_inv_scaled: np.ndarray,
                         dkappa: np.ndarray) -> np.ndarray:
    """The first-order change of D = W diag(r) W^T (``modal_factors``) when kappa changes by
    ``dkappa``: in the eigenbasis V the derivative of the square root divides the change of
    (2 xi)^2 L^-1 diag(kappa) L^-T by r_a + r_b (Daleckii-Krein), so with U = V^T (2 xi L^-1),
    dD = W ((U diag(dkappa) U^T) / (r_a + r_b)) W^T. Where no kappa changes by more than a factor
    1 +- eps, (1 - eps) S <= S + dS <= (1 + eps) S and the second-order remainder is of the order
    eps^2 |D| (eps = 1e-8: below the round-off of D itself). Needs r > 0 (xi > 0)."""
    U = V.T @ L_inv_scaled
    return W @ (((U * dkappa) @ U.T) / (r[:, None] + r)) @ W.T


class EspController(LeafSystem):
    """ESP / ESP+ link-side tracking and damping control (see the module docstring).

    .. pydrake_system::

        name: EspController
        input_ports:
        - link_state
        - motor_state
        - desired_trajectory
        - external_torque
        - stiffness_setting
        output_ports:
        - motor_torque

    Port layouts: see the module docstring; ``external_torque`` (n) exists only with
    ``external_torque_input=True``, ``stiffness_setting`` (1, sigma [deg]) only with
    ``stiffness_input=True``.

    Args:
        arm: ``ElasticJointArm`` (its link model, B and springs are the controller's model).
        variant: "esp" or "esp+".
        K_P: motor-side stiffness gain (scalar, vector or SPD matrix); default the paper's
            diag(1000, 900, 750, 750, 750) for 5 joints.
        damping: ``ModalDamping`` (default xi_D = 0.5, xi_KD = 0.7) or ``ConstantDamping``.
        period: control period [s]; 0 makes the controller continuous (direct feedthrough).
        eta_tol, eta_max_iter: fixed-point tolerance [rad] (the error left in eta is bounded by
            1e-3 eta_tol, ``_solve_eta``) and iteration bound for (38).
        derivatives: "autodiff" or "stencil", how ``LinkModel`` forms the model's time
            derivatives (both model-based; "stencil" is several times cheaper per tick; docs/benchmarks.md).
        external_torque_input: declare an input ``external_torque`` (n) with a measured or
            estimated tau_ext that enters the model's qddot (footnote 13 assumes tau_ext = 0;
            with an unknown tau_ext the loop deviates from (65)-(66) by M^-1 tau_ext terms).
        stiffness_input: declare an input ``stiffness_setting`` with the arm's current sigma
            (an arm built with ``spring_family``); every evaluation (each tick, or each output
            evaluation of the continuous mode) then uses the springs at that sigma. The law is
            the one for constant springs: the terms of dpsi/dsigma sigmadot are neglected
            (quasi-static stiffness changes, the VSA's rate being slow).

    Attributes: ``springs``, the ``SpringSet`` of the arm's ``params.springs`` (the model when
    no setting is given; never changed); ``springs_at(sigma)``, the set at a setting.
    """

    def __init__(self, arm: ElasticJointArm, variant: str = "esp", K_P: ArrayLike | None = None,
                 damping: ModalDamping | ConstantDamping = ModalDamping(), *,
                 period: float = 1e-3, eta_tol: float = 1e-9, eta_max_iter: int = 30,
                 derivatives: str = "autodiff", external_torque_input: bool = False,
                 stiffness_input: bool = False) -> None:
        super().__init__()
        if variant not in VARIANTS:
            raise ValueError(f"variant = {variant!r} is not one of {VARIANTS}")
        self.variant = variant
        self.arm = arm
        n = arm.params.n
        self.n = n
        if K_P is None:
            if n != len(PAPER_K_P):
                raise ValueError(f"K_P must be given for a {n}-joint arm")
            K_P = np.array(PAPER_K_P)
        self.K_P = spd_matrix("K_P", K_P, n)
        K_P_diag = np.diag(self.K_P).copy()
        # diagonal K_P: the motor damping (86)-(87) has a closed form (diagonal motor inertia)
        self._K_P_diag: np.ndarray | None = K_P_diag if np.array_equal(self.K_P, np.diag(K_P_diag)) else None
        if isinstance(damping, ConstantDamping):
            self._D_const: np.ndarray | None = spd_matrix("D", damping.D, n)
            self._KD_const: np.ndarray | None = spd_matrix("K_D", damping.K_D, n)
        elif isinstance(damping, ModalDamping):
            self._D_const = self._KD_const = None
            if damping.xi_D == 0.0:      # D = 0 whatever kappa: (38) is solved in one step
                self._D_const = np.zeros((n, n))
        else:
            raise ValueError(f"damping must be ModalDamping or ConstantDamping, got {damping!r}")
        self.damping = damping
        self.B = arm.params.vector("B")
        # modal K_D with a diagonal K_P: K_D = diag(c sqrt(kappa + K_P)) (ESP), A times that (ESP+),
        # c = 2 xi_KD sqrt(B) (_motor_damping_and_diagonal)
        # (both None only for ModalDamping)
        self._kd_coef = (2.0 * cast(ModalDamping, damping).xi_KD) * np.sqrt(self.B) if (
            self._KD_const is None and self._K_P_diag is not None) else None
        self.period = require_range("period", period, 0.0, None)
        self.eta_tol = require_positive("eta_tol", eta_tol)
        self.eta_max_iter = int(eta_max_iter)
        if self.eta_max_iter < 1:
            raise ValueError(f"eta_max_iter = {eta_max_iter!r} must be >= 1")
        self.model = LinkModel(arm, derivatives=derivatives)
        #: the arm's own springs (``params.springs``); a setting's springs: ``springs_at``
        self.springs = SpringSet(arm.params.springs)
        self._family = arm.transmission.spring_family
        self._link = self.DeclareVectorInputPort("link_state", 2 * n)
        self._motor = self.DeclareVectorInputPort("motor_state", 2 * n)
        self._des = self.DeclareVectorInputPort("desired_trajectory", 5 * n)
        self._ext = self.DeclareVectorInputPort("external_torque", n) if external_torque_input else None
        self._sigma = None
        if stiffness_input:
            if self._family is None:
                raise ValueError("stiffness_input=True needs an ElasticJointArm built with spring_family")
            self._sigma = self.DeclareVectorInputPort("stiffness_setting", 1)
        if self.period > 0:
            self._u = self.DeclareDiscreteState(n)
            # eta and etadot of the last tick: the warm start eta + period etadot of (38)
            self._eta = self.DeclareDiscreteState(np.full(2 * n, np.nan))
            self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
            self.DeclareStateOutputPort("motor_torque", self._u)
        else:
            self.DeclareVectorOutputPort("motor_torque", n, self._calc_continuous)

    # ---- damping design ------------------------------------------------------------------
    def _link_damping(self, L, L_inv, kappa_e):
        """D of (84)-(85) from the Cholesky factor L of M (and L^-1) and kappa(e)."""
        if self._D_const is not None:
            return self._D_const
        return modal_damping_diagonal_stiffness(L, L_inv, kappa_e, cast(ModalDamping, self.damping).xi_D)

    def _motor_damping(self, kappa_e, A):
        """K_D of (86)-(87) with the motor inertia B (ESP) or B_eta = A^T B A (ESP+), both
        diagonal: for a diagonal K_P the modes decouple, K_D = 2 xi_KD diag(sqrt(B (kappa + K_P)))."""
        return self._motor_damping_and_diagonal(kappa_e, A)[0]

    def _motor_damping_and_diagonal(self, kappa_e, A):
        """(K_D, its diagonal if K_D is diagonal by construction, else None)."""
        if self._KD_const is not None:
            return self._KD_const, None
        if self._kd_coef is not None:   # sqrt(B_eta) = A sqrt(B) for ESP+ (A > 0)
            kd = self._kd_coef * np.sqrt(kappa_e + self._K_P_diag)
            if self.variant != "esp":
                kd = A * kd
            return np.diag(kd), kd
        motor_mass = self.B if self.variant == "esp" else A * self.B * A
        return modal_damping_matrix(np.diag(motor_mass), np.diag(kappa_e) + self.K_P,
                                    cast(ModalDamping, self.damping).xi_KD), None

    # ---- the control law -----------------------------------------------------------------
    def springs_at(self, sigma: float | None = None) -> SpringSet:
        """The springs of the law at the stiffness setting ``sigma`` [deg] (the arm's
        ``spring_family``), or the arm's own ``params.springs`` for None. A controller with
        ``stiffness_input`` needs the setting: its springs are those of the input's value."""
        if sigma is None:
            if self._sigma is not None:
                raise ValueError("sigma = None: this EspController reads its springs from the stiffness "
                                 "setting (stiffness_input=True); pass sigma [deg]")
            return self.springs
        if self._family is None:
            raise ValueError(f"sigma = {sigma!r} needs an ElasticJointArm built with spring_family "
                             "(the arm's springs are fixed)")
        return family_spring_set(self._family, sigma)

    def compute(self, q: np.ndarray, qdot: np.ndarray, theta: np.ndarray, thetadot: np.ndarray, desired: np.ndarray,
                eta_guess: np.ndarray | None = None, tau_ext: np.ndarray | None = None, *,
                sigma: float | None = None) -> EspTerms:
        """Evaluate the control law; ``desired`` is the (5, n) array [q_d, ..., q_d^(4)];
        ``eta_guess`` warm-starts the fixed point of (38) (default theta - q_d); ``tau_ext`` is
        the known external link torque (default 0), assumed constant over the tick; ``sigma``
        the stiffness setting [deg] whose springs the law uses (``springs_at``: required with
        ``stiffness_input``, the value of the ``stiffness_setting`` input; None: the arm's own
        springs).

        Pure: the result depends on the arguments only (never on earlier calls or on any
        context), which is what the discrete update and the continuous output call."""
        S = self.springs_at(sigma)
        q, qdot, theta, thetadot, des = _checked_inputs(self.n, q, qdot, theta, thetadot, desired)
        qt = q - des[0]
        phi, phid = theta - q, thetadot - qdot
        # psi, kappa, kappa' at phi and at the start e0 = eta - qt of (38) (n = 0: e0 = phi)
        if eta_guess is None:
            e0 = phi
            psi_phi, kap_phi, dkap_phi = psi_0, kap_0, _ = S.torque_stiffness(phi)
        else:
            e0 = np.asarray(eta_guess, float) - qt
            (psi_phi, psi_0), (kap_phi, kap_0), (dkap_phi, _) = S.torque_stiffness(np.array((phi, e0)))
        tau_link = psi_phi if tau_ext is None else psi_phi + np.asarray(tau_ext, float)
        kap_phid = kap_phi * phid
        mt = self.model.trajectory_terms(q, qdot, tau_link, kap_phid, des)
        L, Li, qdd, qddd = mt.L, mt.L_inv, mt.qddot, mt.qdddot
        Qt = np.array((qdot, qdd, qddd)) - des[1:4]     # rows: first, second, third derivative of qtilde
        qtd, qtdd, qtddd = Qt
        e, psi_e, kap_e, dkap_e, D, it = self._solve_eta(S, e0, psi_0, kap_0, qtd, psi_phi - mt.F, mt.M, L, Li)
        eta = qt + e
        inv_kp = 1.0 / kap_phi
        A = kap_e * inv_kp
        K_D, kd = self._motor_damping_and_diagonal(kap_e, A)
        # rows n, ndot, nddot (D qtd, D qtdd, D qtddd); Remark 5: Ddot, Dddot neglected (exact for constant D)
        nn, nd, ndd = mt.F_rows - Qt @ D.T
        ed = (kap_phid - nd) / kap_e     # etadot - qtdot
        etad = qtd + ed
        dkp_phid = dkap_phi * phid
        thdd0 = qdd + (dkap_e * ed * ed - kap_e * qtdd + ndd - dkp_phid * phid) * inv_kp
        pd = psi_e + (K_D @ etad if kd is None else kd * etad) + (
            self.K_P @ eta if self._K_P_diag is None else self._K_P_diag * eta)
        if self.variant == "esp":
            u = self.B * thdd0 + psi_phi - A * pd
        else:   # Adot = (kappa'(e) ed kappa(phi) - kappa(e) kappa'(phi) phid) / kappa(phi)^2
            adot = thdd0 - (dkap_e * ed - A * dkp_phid) * inv_kp * etad
            u = self.B * adot + psi_phi - pd / A
        return EspTerms(u=u, eta=eta, etadot=etad, qtilde=qt, qtildedot=qtd, A=A, D=D, K_D=K_D, n=nn,
                        ndot=nd, nddot=ndd, qddot=qdd, qdddot=qddd, iterations=it,
                        extra=dict(thetaddot_eta0=thdd0, psi_e=psi_e))

    def external_torque_gain(self, q: np.ndarray, qdot: np.ndarray, theta: np.ndarray, thetadot: np.ndarray,
                             desired: np.ndarray, tau_ext: np.ndarray | None = None, *, eta_guess: np.ndarray | None = None,
                             sigma: float | None = None, step: float = 1e-2) -> np.ndarray:
        """G = du/dtau_ext (n x n) of ``compute`` at its arguments: how the known external torque
        moves the motor torque through the model's qddot = M^-1 (psi + tau_ext - C qdot - g) and
        from there ndot, nddot (39)-(40), etadot and thetaddot (44) ((38) itself does not contain
        qddot). u is a quadratic function of tau_ext (qddot and qdddot are affine in it, ESP+'s
        adot has the products kappa'(e) (etadot - qtdot)^2), so the central difference of ``step``
        [Nm] is exact up to round-off."""
        t0 = np.zeros(self.n) if tau_ext is None else np.asarray(tau_ext, float)
        G = np.empty((self.n, self.n))
        for k in range(self.n):
            d = np.zeros(self.n)
            d[k] = step
            up = self.compute(q, qdot, theta, thetadot, desired, eta_guess, t0 + d, sigma=sigma).u
            down = self.compute(q, qdot, theta, thetadot, desired, eta_guess, t0 - d, sigma=sigma).u
            G[:, k] = (up - down) / (2.0 * step)
        return G

    def _solve_eta(self, S, e, psi_e, kap_e, qtd, rhs, M, L, Li):
        """e = eta - qt from (38) for the springs ``S``, psi(e) = psi(theta - q) - F0 + D(kappa(e)) qtd (``rhs`` = psi(theta
        - q) - F0), by a fixed point over D: each iteration takes D at the current e and one
        Newton step of psi(e) = rhs + D qtd, or, for a step above 1e-2 rad, psi^-1 itself
        (safeguarded, ``SpringSet.inverse``), from e with psi(e) and kappa(e) given (the caller's
        start: n = 0, e = theta - q, i.e. eta = theta - q_d, or its warm start).

        Converged when the error left after a step s, c s / (1 - c) + sigma s^2 (sigma = sup
        |kappa'| / kappa; sigma s^2 bounds the Newton remainder with a factor 2 to spare), is
        <= 1e-3 eta_tol, c bounding the contraction of the fixed point: a relative change eps of
        every kappa changes D by at most eps/2 |D| (D/(2 xi) is the geometric mean of M and
        diag(kappa), monotone and of degree 1/2), |D| <= 2 xi (trace(M) kappa_max)^(1/2) and
        eps <= sigma s, so c <= sigma xi (trace(M) kappa_max)^(1/2) |qtd| / kappa_min (small near
        the trajectory: one iteration then certifies the result). Where that bound is not below 1
        (fast tracking errors after an impact), once the step is <= eta_tol c is the observed
        ratio of the last two steps; after the first iteration, without an observed ratio, the
        step itself must be <= 1e-3 eta_tol (c <= 1/2 taken). (The step <= eta_tol alone, the
        rule before, left c eta_tol / (1 - c) rad: up to 1.5e-7 Nm in the torques where c ~ 0.2
        after an impact.) If the fixed point does not contract (``eta_max_iter``), damped Newton on the
        whole relation (``_eta_newton``). Returns (e, psi(e), kappa(e), kappa'(e), D at e,
        iterations)."""
        if self._D_const is not None:     # constant D: one psi^-1 is exact
            e = S.inverse(rhs + self._D_const @ qtd, guess=e)
            return (e,) + tuple(S.torque_stiffness(e)) + (self._D_const, 1)
        Lis = (2.0 * cast(ModalDamping, self.damping).xi_D) * Li   # no constant D: modal
        sigma = S.max_relative_stiffness_slope
        c_D = None      # c <= c_D kmax^1/2 / kmin, computed where needed
        tol, err_tol = self.eta_tol, 1e-3 * self.eta_tol
        step = last = math.inf
        for it in range(1, self.eta_max_iter + 1):
            kap = kap_e
            W, r, V = modal_factors(L, Lis, kap)
            target = rhs + W @ (r * (qtd @ W))          # psi(e_new) = rhs + D(e) qtd
            de = (psi_e - target) / kap
            step = float(abs(de).max())                 # = max |eta_new - eta|
            if step <= 1e-2:
                e = e - de
            else:
                e_new = S.inverse(target, guess=e)
                step = float(abs(e_new - e).max())
                e = e_new
            psi_e, kap_e, dkap_e = S.torque_stiffness(e)
            newton_left = sigma * step * step
            if it == 1 and step + newton_left <= err_tol:
                break       # no contraction observed yet: c <= 1/2 taken, the error is then <= the step
            if c_D is None:
                c_D = sigma * cast(ModalDamping, self.damping).xi_D * math.sqrt(float(np.trace(M)) * float(qtd @ qtd))
            c = c_D * math.sqrt(float(kap.max())) / float(kap.min())
            if step <= tol and it > 1:
                c = min(c, step / last)
            if c < 1.0 and c * step / (1.0 - c) + newton_left <= err_tol:
                break
            last = step
        else:
            e = self._eta_newton(L, Li, e, rhs, qtd, step, springs=S)
            psi_e, kap_e, dkap_e = S.torque_stiffness(e)
            W, r, _ = modal_factors(L, Lis, kap_e)
            return e, psi_e, kap_e, dkap_e, (W * r) @ W.T, it
        # D at kappa(e) from the last iteration's factors (at kappa): as they are where its step
        # changed no kappa by more than 1e-12 relative (D by at most half that: a torque change
        # below 1e-10 Nm even after the impact), with the first-order change (modal_damping_change)
        # where it changed none by more than 1e-8, else anew
        D = (W * r) @ W.T
        if sigma * step <= 1e-12:
            pass
        elif sigma * step <= 1e-8:
            D = D + modal_damping_change(W, r, V, Lis, kap_e - kap)
        else:
            W, r, _ = modal_factors(L, Lis, kap_e)
            D = (W * r) @ W.T
        return e, psi_e, kap_e, dkap_e, D, it

    def _eta_newton(self, L, Li, e, rhs, qtd, last_step, max_iter: int = 50, *, springs=None) -> np.ndarray:
        """Newton on H(e) = psi(e) - rhs - D(M, kappa(e)) qtd = 0 (M = L L^T, Li = L^-1), i.e. (38) with e = eta - qt and
        rhs = psi(theta - q) - F0, from the fixed point's last iterate. The fixed point contracts
        with the factor ~ |dD/de qtd| / kappa(e), which exceeds 1 when an impact gives large
        tracking velocities on soft, stiffening springs; Newton (Jacobian by central
        differences of the damping design, steps of at most 0.05 rad, halved until |H|
        decreases) converges there. ``springs``: the law's ``SpringSet`` (default the arm's own)."""
        S = self.springs if springs is None else springs

        def H(x):
            return S.torque(x) - rhs - self._link_damping(L, Li, S.stiffness(x)) @ qtd

        h = 1e-7
        step = last_step
        for _ in range(max_iter):
            r = H(e)
            J = np.empty((self.n, self.n))
            for j in range(self.n):
                d = np.zeros(self.n)
                d[j] = h
                J[:, j] = (H(e + d) - H(e - d)) / (2.0 * h)
            de = np.linalg.solve(J, r)
            norm = float(np.max(np.abs(r)))
            lam = min(1.0, 0.05 / max(float(np.max(np.abs(de))), 1e-300))   # at most 0.05 rad per step
            while lam > 1e-6:   # backtracking: accept only steps that reduce |H|
                trial = np.max(np.abs(H(e - lam * de)))
                if np.isfinite(trial) and trial < norm:
                    break
                lam *= 0.5
            e = e - lam * de
            step = float(np.max(np.abs(lam * de)))
            if step <= self.eta_tol:
                return e
        # where Newton stalls short of a root (a local minimum of |H|) the relation has folded: its
        # Jacobian, scaled by diag(kappa)^-1 (1 at qtdot = 0), has lost its positive determinant
        # (Assumption 4), the branch of the warm start has ended
        r = H(e)
        for j in range(self.n):
            d = np.zeros(self.n)
            d[j] = h
            J[:, j] = (H(e + d) - H(e - d)) / (2.0 * h)
        det = float(np.linalg.det(J / S.stiffness(e)[:, None]))
        fold = (f"; the relation folds (Assumption 4 lost: det(diag(kappa)^-1 dH/de) = {det:.3f} at the last iterate, "
                f"|H| = {float(np.max(np.abs(r))):.2e} Nm) under the damping term D(kappa(e)) qtdot, "
                f"|qtdot| = {float(np.max(np.abs(qtd))):.1f} rad/s") if det < 0.1 else ""
        raise EtaSolverError(f"eta relation (38) not solved: the fixed point stopped after {self.eta_max_iter} "
                             f"iterations (step {last_step:.3e} rad) and Newton after {max_iter} "
                             f"(step {step:.3e} rad > tol {self.eta_tol:.1e}){fold}")

    def _linear_law(self, q, qdot, theta, thetadot, desired) -> np.ndarray:
        """Fig. 9: the linear-spring form (requires linear springs and ConstantDamping)."""
        if not self.springs.is_linear or self._D_const is None:
            raise ValueError("the Fig. 9 form needs linear springs and ConstantDamping")
        K = self.springs.stiffness(np.zeros(self.n))
        des = np.asarray(desired, float).reshape(5, self.n)
        q_d, qdot_d, qddot_d, q_d3, _ = des
        qtd = qdot - qdot_d
        qdd = self.model.qddot(q, qdot, K * (theta - q))
        qddd = self.model.qdddot(q, qdot, qdd, K * (thetadot - qdot))
        F0, F1, F2 = self.model.F_derivatives(q, qdot, qdd, qddd, des)
        D, K_D = self._D_const, self._KD_const
        nn = F0 - D @ qtd
        nd = F1 - D @ (qdd - qddot_d)
        ndd = F2 - D @ (qddd - q_d3)
        eta = theta - q_d - nn / K
        etad = thetadot - qdot_d - nd / K
        return self.B * (qddot_d + ndd / K) + nn - K_D @ etad - self.K_P @ eta

    # ---- system plumbing -----------------------------------------------------------------
    def _inputs(self, context) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = self.n
        xl = self._link.Eval(context)
        xm = self._motor.Eval(context)
        return xl[:n], xl[n:], xm[:n], xm[n:], self._des.Eval(context).reshape(5, n)

    def _tau_ext(self, context):
        return None if self._ext is None else self._ext.Eval(context)

    def _sigma_of(self, context):
        """The stiffness setting [deg] of the input (None without ``stiffness_input``)."""
        return None if self._sigma is None else self._sigma.Eval(context)[0]

    def _update(self, context, discrete_state):
        # discrete_state holds the context's values: read and write its views
        last = discrete_state.get_mutable_value(self._eta)     # [eta, etadot], NaN before the first tick
        n = self.n
        guess = None if last[0] != last[0] else last[:n] + self.period * last[n:]
        terms = self.compute(*self._inputs(context), eta_guess=guess, tau_ext=self._tau_ext(context),
                             sigma=self._sigma_of(context))
        discrete_state.get_mutable_value(self._u)[:] = terms.u
        last[:n] = terms.eta
        last[n:] = terms.etadot

    def _calc_continuous(self, context, output):
        output.SetFromVector(self.compute(*self._inputs(context), tau_ext=self._tau_ext(context),
                                          sigma=self._sigma_of(context)).u)
