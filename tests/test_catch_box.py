"""The 3-D catching box (systems/catching/catch_box.py): Table I's restitution and ball radius,
validated fields, the mounting on the LWR's hand and the solid parts that bound the inner volume."""
import math

import numpy as np
import pytest

from systems.catching.catch_box import BOX_BODY, CatchBox3D
from systems.catching.robot import TABLE_I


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
