"""The 3-D catching box (systems/catching/catch_box.py): Table I's restitution and ball radius,
validated fields, the mounting on the LWR's hand and the solid parts that bound the inner volume."""
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from systems.catching.catch_box import BOX_BODY, BallBoxContact, BoxBall3D, CatchBox3D, restitution_damping_ratio
from systems.catching.robot import TABLE_I
from systems.catching.zeno import zeno_time_max
from systems.common.poses import pose_vector
from systems.common.simulation import SimulatorSettings, make_simulator


def test_defaults_follow_table_i_and_name_the_hand():
    box = CatchBox3D()
    assert box.rho == TABLE_I["rho"] == 0.35 and box.ball_radius == TABLE_I["r"] == 0.015
    assert box.body == BOX_BODY == "hand"
    assert box.play == pytest.approx(0.5 * box.inner_size - box.ball_radius)
    # the box opens along the hand's tool axis x_H (urdf/README.md: EE x = flange z)
    np.testing.assert_allclose(box.normal_in_body(), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(box.X_HB().translation(), box.position_in_body)


@pytest.mark.parametrize("field, value, match", [
    ("inner_size", 0.03, r"CatchBox3D.inner_size = 0.03 is outside the valid range \(2 ball_radius = 0.03"),
    ("inner_size", -1.0, "CatchBox3D.inner_size"),
    ("wall_height", 0.0, "CatchBox3D.wall_height = 0.0"),
    ("rho", 1.0, r"CatchBox3D.rho = 1.0 is outside the valid range \(0, 1\)"),
    ("rho", 0.0, "CatchBox3D.rho"),
    ("ball_radius", -0.015, "CatchBox3D.ball_radius"),
    ("thickness", math.nan, "CatchBox3D.thickness"),
    ("mass", 0.0, "CatchBox3D.mass"),
    ("position_in_body", (0.0, 0.0), "CatchBox3D.position_in_body"),
    ("rpy_in_body", (0.0, "x", 0.0), r"CatchBox3D.rpy_in_body\[1\]"),
    ("body", "", "CatchBox3D.body"),
    ("name", "", "CatchBox3D.name"),
    ("rho", "0.35", "CatchBox3D.rho"),
])
def test_bad_values_name_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        CatchBox3D(**{field: value})


def test_solid_parts_bound_the_inner_volume_and_ball_in_box_agrees():
    """The five parts' inner faces lie exactly on the inner volume |x|, |y| <= s/2, z >= 0 (B frame),
    the walls reach wall_height; a ball centre inside the volume (clear of the walls by r) is in the
    box, one beyond a wall, below the bottom or above the rim is not."""
    box = CatchBox3D(inner_size=0.08, wall_height=0.025, thickness=0.004)
    s, h, r = box.inner_size, box.wall_height, box.ball_radius
    parts = {name: (np.array(size), np.array(c)) for name, size, c in box.collision_boxes()}
    assert len(parts) == 5 and all(n.startswith(box.name) for n in parts)
    lo = {n: c - 0.5 * sz for n, (sz, c) in parts.items()}
    hi = {n: c + 0.5 * sz for n, (sz, c) in parts.items()}
    b = f"{box.name}_bottom"
    assert hi[b][2] == pytest.approx(0.0) and lo[b][2] == pytest.approx(-box.thickness)
    assert lo[f"{box.name}_wall_xp"][0] == pytest.approx(0.5 * s) and hi[f"{box.name}_wall_xn"][0] == pytest.approx(-0.5 * s)
    assert lo[f"{box.name}_wall_yp"][1] == pytest.approx(0.5 * s) and hi[f"{box.name}_wall_yn"][1] == pytest.approx(-0.5 * s)
    for w in ("xp", "xn", "yp", "yn"):
        assert hi[f"{box.name}_wall_{w}"][2] == pytest.approx(h) and lo[f"{box.name}_wall_{w}"][2] == pytest.approx(0.0)
    assert box.ball_in_box([0.0, 0.0, r]) and box.ball_in_box([box.play, -box.play, r])
    assert not box.ball_in_box([box.play + 1e-4, 0.0, r])
    assert not box.ball_in_box([0.0, 0.0, r - 1e-4]) and box.ball_in_box([0.0, 0.0, r - 1e-4], tol=2e-4)
    assert not box.ball_in_box([0.0, 0.0, h + 1e-4])


# ---- the ball and its contact with the box (BoxBall3D) -------------------------------------------

G = 9.81
BOX_ORIGIN = np.array([0.2, -0.1, 1.0])


def _drop(box, p0, v0, duration, *, period=1e-4, R=np.eye(3)):
    """The ball released at p0 with v0 (world) over a box at rest at BOX_ORIGIN (rotation R);
    returns (t, ball states (N, 6), number of touching parts (N,))."""
    b = DiagramBuilder()
    ball = b.AddSystem(BoxBall3D(box))
    pose = b.AddSystem(ConstantVectorSource(pose_vector(BOX_ORIGIN, R)))
    twist = b.AddSystem(ConstantVectorSource(np.zeros(6)))
    b.Connect(pose.get_output_port(), ball.GetInputPort("box_pose"))
    b.Connect(twist.get_output_port(), ball.GetInputPort("box_spatial_velocity"))
    log = b.AddSystem(VectorLogSink(6, period))
    b.Connect(ball.GetOutputPort("ball_state"), log.get_input_port())
    flag = b.AddSystem(VectorLogSink(1, period))
    b.Connect(ball.GetOutputPort("in_contact"), flag.get_input_port())
    sim = make_simulator(b.Build(), SimulatorSettings(accuracy=1e-6, max_step_size=1e-3))
    root = sim.get_mutable_context()
    ball.set_ball_state(ball.GetMyMutableContextFromRoot(root), p0, v0)
    sim.AdvanceTo(duration)
    return log.FindLog(root).sample_times(), log.FindLog(root).data().T, flag.FindLog(root).data()[0]


def _linear_contact_rebound(v0, k, m, zeta, g):
    """Closed form of the linear spring-dashpot contact with gravity: m d'' = m g - k d - c d',
    d(0) = 0, d'(0) = v0 (d the penetration); returns the speed at which d returns to 0."""
    w = math.sqrt(k / m)
    wd = w * math.sqrt(1 - zeta ** 2)
    d_eq = m * g / k
    A = -d_eq
    B = (v0 + zeta * w * A) / wd

    def d(t):
        return d_eq + math.exp(-zeta * w * t) * (A * math.cos(wd * t) + B * math.sin(wd * t))

    def ddot(t):
        e = math.exp(-zeta * w * t)
        return e * (-zeta * w * (A * math.cos(wd * t) + B * math.sin(wd * t))
                    + wd * (-A * math.sin(wd * t) + B * math.cos(wd * t)))

    lo, hi = 0.5 * math.pi / wd, 1.5 * math.pi / wd      # d > 0 at lo, < 0 at hi: bisect
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if d(mid) > 0 else (lo, mid)
    t_end = 0.5 * (lo + hi)
    return -ddot(t_end)


def test_restitution_is_rho_at_every_speed_and_the_simulated_rebound_matches_the_closed_form():
    box, c = CatchBox3D(), BallBoxContact()
    zeta = restitution_damping_ratio(box.rho)
    for v0 in (0.1, 0.68, 3.0):     # without gravity the rebound is rho whatever the speed
        assert _linear_contact_rebound(v0, c.stiffness, c.mass, zeta, 0.0) / v0 == pytest.approx(box.rho, rel=1e-9)
    v0 = 2.0                        # a ball dropped onto the bottom of the resting box
    h = v0 ** 2 / (2 * G)
    t, X, n = _drop(box, BOX_ORIGIN + [0.01, 0.0, box.ball_radius + h], np.zeros(3), 0.30)
    on = np.flatnonzero(np.diff((n > 0).astype(int)) == 1)
    off = np.flatnonzero(np.diff((n > 0).astype(int)) == -1)
    v_in = -X[on[0], 5]
    v_out = X[off[0] + 1, 5]
    # impact speed sqrt(2 g h) (to the 0.1 ms sample before contact), rebound = closed form with gravity
    assert v_in == pytest.approx(v0, rel=2e-3)
    expected = _linear_contact_rebound(v_in, c.stiffness, c.mass, zeta, G)
    assert v_out == pytest.approx(expected - G * (t[off[0] + 1] - t[off[0]]), rel=5e-3)
    assert v_out / v_in == pytest.approx(box.rho, rel=0.02)       # gravity in the 4 ms contact: < 2 %
    assert np.abs(X[:, :2] - X[0, :2]).max() < 1e-12    # a vertical drop stays vertical


def test_dropped_ball_comes_to_rest_in_the_box_within_the_zeno_bound():
    """A ball dropped from h with the box at rest: relative acceleration gamma = g, so (27) with
    gamma_min = gamma_max = g is the exact rigid Zeno time sqrt(2h/g) (1 + rho) / (1 - rho).
    Each compliant contact lasts pi / omega_d instead of 0, which the bound is allowed."""
    box, c = CatchBox3D(), BallBoxContact()
    h = 0.05
    Z = float(zeno_time_max(h, 0.0, box.rho, G, G))
    assert Z == pytest.approx(math.sqrt(2 * h / G) * (1 + box.rho) / (1 - box.rho), rel=1e-9)
    t, X, n = _drop(box, BOX_ORIGIN + [0.0, 0.02, box.ball_radius + h], np.zeros(3), 0.40, period=2e-4)
    inside = n > 0
    rest = t[np.flatnonzero(~inside)[-1] + 1]          # from here on in contact for good
    on = np.flatnonzero(np.diff(inside.astype(int)) == 1)
    zeta = restitution_damping_ratio(box.rho)
    contact_time = math.pi / (math.sqrt(c.stiffness / c.mass) * math.sqrt(1 - zeta ** 2))
    assert math.sqrt(2 * h / G) < rest <= Z + len(on) * contact_time
    assert np.abs(X[-1, 3:]).max() < 1e-3 and box.ball_in_box(X[-1, :3] - BOX_ORIGIN, tol=1e-4)


@pytest.mark.parametrize("wall_height, stays", [(CatchBox3D().wall_height, True), (0.005, False)])
def test_walls_keep_a_sliding_ball_table_i_walls_do_not(wall_height, stays):
    """A ball sliding on the bottom at 3 m/s towards a wall: the default walls return it (it ends at
    rest in the box), Table I's 5 mm wall (h_max) lets it hop over the edge."""
    box = CatchBox3D(wall_height=wall_height)
    t, X, n = _drop(box, BOX_ORIGIN + [0.0, 0.0, box.ball_radius - 1e-5], [3.0, 0.6, 0.0], 0.6, period=1e-3)
    end = X[-1, :3] - BOX_ORIGIN
    assert box.ball_in_box(end, tol=1e-4) == stays
    if stays:
        assert np.abs(X[-1, 3:]).max() < 1e-3
        assert X[:, 0].max() - BOX_ORIGIN[0] <= box.play + 0.004     # the wall's compliance only
    else:
        assert end[0] > box.inner_size and end[2] < 0.0              # off the box and falling


def test_a_tilted_box_holds_the_ball_against_its_lower_wall():
    """The box tilted by 45 deg about x (its normal towards -y, up): a ball dropped in slides
    down to the lower wall (y_B = -play) and rests there, touching the bottom and that wall."""
    box = CatchBox3D()
    a = math.radians(45.0)
    R = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    t, X, n = _drop(box, BOX_ORIGIN + R @ [0.0, 0.0, box.ball_radius + 0.03], np.zeros(3), 0.6, period=1e-3, R=R)
    end_B = R.T @ (X[-1, :3] - BOX_ORIGIN)
    assert box.ball_in_box(end_B, tol=1e-4) and n[-1] == 2
    assert end_B[1] == pytest.approx(-box.play, abs=1e-4) and np.abs(X[-1, 3:]).max() < 1e-3
