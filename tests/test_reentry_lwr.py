"""The re-entry on the flexible-joint LWR (simulate_dribbling_arm(cycle_feedback=True)): with the
ball 10 % heavier than the model the default loop loses it at 2.6 s (the ramp-in's catches leave it
off the weakly attracting orbit); the re-entry shifts the hand's clock and height after the ramp-in
and keeps it. One 3.5 s run."""
import numpy as np
import pytest

from diagrams.dribbling.arm import simulate_dribbling_arm
from systems.dribbling.model_errors import ModelErrors


@pytest.mark.slow
def test_reentry_keeps_the_heavier_ball_on_the_lwr():
    r = simulate_dribbling_arm(duration=3.5, model_errors=ModelErrors(ball_mass=0.1), cycle_feedback=True)
    assert not r.ball_lost
    shift = r.meta["hand_shift"]
    t = r.t
    assert np.all(shift[t < 0.5] == 0.0)                        # nothing during the ramp-in
    assert shift[:, 0].max() > 0.05 and shift[:, 3].min() < -0.03   # the clock shifted later, the hand lowered
    # the ball leaves each contact after the ramp-in within 0.4 m/s of the orbit's 2.6 m/s
    off = np.where(np.diff(r.contact_flags[:, 1]) < -0.5)[0] + 1
    v_rel = r.ball_velocity[off[t[off] > 1.0], 2]
    assert v_rel.size >= 3 and np.all(np.abs(v_rel + 2.6) < 0.4)
