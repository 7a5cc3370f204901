"""6-DoF dribbling diagrams (Sec. V-C to V-E): closed loop from force information only."""
import numpy as np
import pytest

from diagrams.dribbling_arm import observer_errors, simulate_dribbling_planar


@pytest.fixture(scope="module")
def planar():
    return simulate_dribbling_planar(duration=4.0)


def test_planar_dribbling_keeps_the_ball_and_converges_laterally(planar):
    r = planar
    assert not r.ball_lost
    assert r.t[-1] == pytest.approx(4.0, abs=2e-3)
    # one hand contact per 0.52 s cycle: count rising edges of the hand-contact flag
    rises = np.sum(np.diff(r.contact_flags[:, 1]) > 0.5)
    assert rises >= int(4.0 / 0.52) - 1
    # the ball stays in the y-z plane (3-DoF ball by symmetry)
    assert np.abs(r.ball_position[:, 0]).max() < 1e-9
    # lateral error shrinks from 5 cm at release
    d = r.ball_cylindrical[:, 1]
    assert abs(d[0] - 0.6) > 0.04
    assert np.abs(d[r.t > 3.0] - 0.6).max() < 0.01


def test_planar_observer_tracks_the_ball_from_force_only(planar):
    e = observer_errors(planar, after=1.0)
    assert e["raw_contact"] < 0.015
    assert e["raw_all"] < 0.03


def test_bad_arguments():
    with pytest.raises(ValueError, match="duration"):
        simulate_dribbling_planar(duration=0.0)
    with pytest.raises(ValueError, match="feedback"):
        simulate_dribbling_planar(duration=1.0, feedback="camera")
    with pytest.raises(ValueError, match="ball_start"):
        simulate_dribbling_planar(duration=1.0, ball_start=(0, 0.6, 0.05))
    with pytest.raises(ValueError, match="setpoints"):
        simulate_dribbling_planar(duration=1.0, setpoints=[])
