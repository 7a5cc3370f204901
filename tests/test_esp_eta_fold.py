"""Where ESP+'s eta relation (38) has no solution on its branch: the fold of the relation under
the link damping D(kappa(e)) qtdot of the modal design (84)-(85), on the inputs recorded where the
elastic dribbling arm's fault campaign stopped (sensor noise x1, seed 0, t = 7.025 s), and the
fold's closed form for one joint with an exponential (BAVS-like) spring."""
import math

import numpy as np
import pytest

from systems.elastic.arm import ArmParams, ElasticJointArm, hasy_arm_params
from systems.elastic.esp import PAPER_K_P, EspController, EtaSolverError, ModalDamping, modal_damping_matrix
from systems.elastic.springs import ProgressiveSpring

# The ESP+ inputs of the failing tick (the campaign's elastic loop, 0.05 Nm joint-torque noise,
# seed 0: the arm had been diverging for 0.8 s after a contact that saturated the motors; the
# forearm rotation turned at -31 rad/s). Recorded with full precision.
Q = np.array((1.8830658262099933, 1.2648282616272775, -0.3297577991185531, -2.2566020821203474, -2.5079848655617867))
QDOT = np.array((0.5363456967368064, 0.5768592075792173, -0.4742982492006636, -1.2623341930894714, -31.13672429928069))
THETA = np.array((1.721343177872741, 1.6508701901457967, -0.0511939216629029, -2.3853215494748317, -2.2442692654717775))
THETADOT = np.array((0.6182716679550907, -3.526393241924018, -1.3794513975775513, -0.78178643498727, -10.907949320048667))
GUESS = np.array((0.0037258496834364956, -0.13914883633414366, 9.448271925884284e-05, 0.002832174084941908, -0.7889547618745109))
TAU_EXT = np.array((-0.017164357863402802, 0.009394140531477559, -0.002569400834835266, -0.011360580150202687, -0.010994398816783027))
DESIRED = np.array((1.8627951027110492, 1.2693628671317214, -0.3282811765889592, -2.293650909985356, -2.0741334392750757, 0.4573701659692329, 0.3462430555872378, 0.791473111911892, -0.8413641666579307, 0.5401331781978026, -26.601298399673063, 85.79603981682409, 84.50272286210708, -24.794414292190936, 118.00142655541323, 100.64743481049794, -167.0669023264953, -421.5645960547393, 168.24874841335128, -611.3303719580788, 44793.415173459834, -79378.75119019447, -69609.60840267326, 29464.04520009946, -93385.80942427478)).reshape(5, 5)
#: A root of (38) at these inputs (Levenberg-Marquardt from 30 starts found only this one),
#: 0.38 rad away from the warm start's branch on joint 5.
ROOT_E = np.array((-0.0164, -0.1322, 0.0002, -0.0342, 0.0286))


def _campaign_esp():
    arm = ElasticJointArm(hasy_arm_params(sigma_deg=0.0, model="hasy_arm_5dof_dribbling.urdf"))
    return EspController(arm, "esp+", K_P=np.array(PAPER_K_P), damping=ModalDamping(0.5, 0.7), derivatives="stencil",
                         external_torque_input=True, eta_max_iter=40, eta_tol=1e-9)


def _relation(esp, tau_ext):
    """H(e) = psi(e) - psi(theta - q) + F0 - D(kappa(e)) qtdot, the relation (38) in e = eta - qtilde."""
    S = esp.springs
    mt = esp.model.trajectory_terms(Q, QDOT, S.torque(THETA - Q) + tau_ext, S.stiffness(THETA - Q) * (THETADOT - QDOT),
                                    DESIRED)
    rhs, qtd = S.torque(THETA - Q) - mt.F, QDOT - DESIRED[1]
    return lambda e: S.torque(e) - rhs - esp._link_damping(mt.L, mt.L_inv, S.stiffness(e)) @ qtd


def _jacobian(H, e, h=1e-7):
    return np.column_stack([(H(e + h * d) - H(e - h * d)) / (2 * h) for d in np.eye(e.size)])


def test_recorded_failure_is_a_fold_not_a_missing_root():
    """The solver refuses the tick and names the fold; the relation does have a root, but on
    another branch: Newton from the recorded root converges (|H| < 1e-10 Nm) with a positive
    scaled Jacobian determinant, 0.38 rad from the warm start on joint 5, while the warm start's
    branch ends where det(diag(kappa)^-1 dH/de) has dropped to 0."""
    esp = _campaign_esp()
    with pytest.raises(EtaSolverError, match=r"folds \(Assumption 4 lost: det\(diag\(kappa\)\^-1 dH/de\) = -?0\.0"):
        esp.compute(Q, QDOT, THETA, THETADOT, DESIRED, eta_guess=GUESS, tau_ext=TAU_EXT)
    H = _relation(esp, TAU_EXT)
    e = ROOT_E.copy()
    for _ in range(20):
        e = e - np.linalg.solve(_jacobian(H, e), H(e))
    assert np.max(np.abs(H(e))) < 1e-10
    assert np.linalg.det(_jacobian(H, e) / esp.springs.stiffness(e)[:, None]) > 0.5
    e_warm = GUESS - (Q - DESIRED[0])
    assert abs(e[4] - e_warm[4]) > 0.3 and np.max(np.abs(e[:4] - e_warm[:4])) < 0.01
    # along joint 5 from the warm start towards the root, H_5 is not monotone: the fold
    ts = np.linspace(0.0, 1.0, 41)
    h5 = np.array([H(e_warm + t * (e - e_warm))[4] for t in ts])
    assert np.any(np.diff(h5) < 0) and np.any(np.diff(h5) > 0)


# one joint without gravity (urdf/single_elastic_joint.urdf, M = 0.1 kg m^2) on psi = tau_c sinh(e / phi_c)
M_ROD, TAU_C, PHI_C, XI = 0.1, 0.48, 0.12, 0.5


def test_single_joint_fold_velocity_closed_form():
    """With D = 2 xi sqrt(M kappa(e)) (the modal design for n = 1) the relation's slope is
    H'(e) = kappa (1 - xi sqrt(M / kappa) (kappa' / kappa) qtdot); it first vanishes, at
    cosh(e / phi_c) = sqrt(3), for qtdot* = 3^(3/4) / sqrt(2) sqrt(tau_c phi_c) / (xi sqrt(M)) =
    2.447 rad/s: the controller's own damping design gives min_e H' > 0 below and < 0 above."""
    S = ProgressiveSpring(0.0, TAU_C, PHI_C)
    q_star = 3 ** 0.75 / math.sqrt(2) * math.sqrt(TAU_C * PHI_C) / (XI * math.sqrt(M_ROD))
    assert q_star == pytest.approx(2.447, abs=1e-3)
    M = np.array([[M_ROD]])

    def D(e):
        return modal_damping_matrix(M, np.array([[float(S.stiffness(e))]]), XI)[0, 0]

    assert D(0.1) == pytest.approx(2 * XI * math.sqrt(M_ROD * float(S.stiffness(0.1))), rel=1e-12)
    es = np.linspace(0.0, 0.4, 4001)

    def min_slope(qtd):
        H = np.array([float(S.torque(e)) - D(e) * qtd for e in es])
        return float(np.min(np.diff(H) / np.diff(es)))

    assert min_slope(0.98 * q_star) > 0.0 > min_slope(1.02 * q_star)
    e_fold = PHI_C * math.acosh(math.sqrt(3.0))
    H = np.array([float(S.torque(e)) - D(e) * 1.02 * q_star for e in es])
    assert es[int(np.argmin(np.diff(H)))] == pytest.approx(e_fold, abs=0.01)


@pytest.mark.parametrize("variant", ["esp", "esp+"])
def test_single_joint_below_the_fold_solves_every_relation(variant):
    """Below qtdot* the relation is monotone: the controller solves (38) from its default start
    for every spring load and tracking velocity of a grid, the closed-form D at its e."""
    arm = ElasticJointArm(ArmParams(springs=(ProgressiveSpring(0.0, TAU_C, PHI_C),), B=(0.02,),
                                    model="single_elastic_joint.urdf", name="joint"))
    esp = EspController(arm, variant, K_P=50.0, damping=ModalDamping(XI, 0.7), period=0.0)
    q_star = 3 ** 0.75 / math.sqrt(2) * math.sqrt(TAU_C * PHI_C) / (XI * math.sqrt(M_ROD))
    des = np.array([[0.0], [0.3], [2.0], [0.0], [0.0]])
    spring = ProgressiveSpring(0.0, TAU_C, PHI_C)
    for phi in (-0.3, -0.05, 0.0, 0.1, 0.35):
        for qtd in np.linspace(-0.95 * q_star, 0.95 * q_star, 9):
            t = esp.compute([0.0], [0.3 + qtd], [phi], [0.0], des)
            e = float(t.eta[0] - t.qtilde[0])
            D = 2 * XI * math.sqrt(M_ROD * float(spring.stiffness(e)))
            assert float(t.D[0, 0]) == pytest.approx(D, rel=1e-9)
            # (38) for n = 1 without gravity: psi(e) = psi(phi) - M qddot_d + D qtdot
            assert float(spring.torque(e)) == pytest.approx(float(spring.torque(phi)) - M_ROD * 2.0 + D * qtd, abs=1e-9)
