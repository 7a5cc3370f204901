"""Named failures of run results: the one documented set of names (issue 17, item 5).

A run result that can fail carries ``failure``: None when the run did what it was asked to do,
else one of the names of ``FAILURES``; and ``reason``: the detail in words (an exception's
message, the time it happened), None on success. A failure is an outcome of the run, not an
error of its arguments: bad arguments still raise ``ValueError`` before anything is simulated.
Statistics count each name on its own (``failure_counts``): a lost ball (physics) is never
folded into a controller failure (numerics), or the other way round.

Names:

* ``"ball_lost"``: the ball left the hand for good: no hand contact for more than two nominal
  cycles after a contact, or no first contact by the end of the ramp-in plus three cycles
  (``diagrams.dribbling.arm.lost_ball_monitor``); for the 1-DoF run also a ball that came to
  rest on the floor. The results keep ``ball_lost`` (True exactly for this failure).
* ``"controller"``: the controller could not compute a command and the run stopped there:
  ESP / ESP+ did not solve its fixed point (38) (``systems.elastic.esp.EtaSolverError``).
  The ball was not lost: ``ball_lost`` is False and ``lost_time`` NaN.

Which result can end how: the 1-DoF dribbling run (``diagrams.dribbling.one_dof``) and the
ideal-hand and LWR arm runs (``diagrams.dribbling.arm``): ``"ball_lost"``; the elastic-arm run
(``diagrams.dribbling.elastic_arm``): ``"ball_lost"`` or ``"controller"``; the ESP experiments
(``diagrams.esp.experiments``): ``"controller"``. The acceleration-observer study
(``diagrams.dribbling.observer_study``) has no ball and no iterative controller: it cannot fail.
"""
from __future__ import annotations

from collections.abc import Iterable

BALL_LOST = "ball_lost"
CONTROLLER = "controller"

#: Every failure name with what it means (module docstring).
FAILURES = {
    BALL_LOST: "the ball left the hand for good (no hand contact for more than two cycles, or it came to rest)",
    CONTROLLER: "the controller could not compute a command (ESP's fixed point (38) not solved); the run stopped",
}


def check_failure(failure) -> str | None:
    """``failure`` if it is None or a documented name, else ``ValueError`` naming the valid ones."""
    if failure is not None and failure not in FAILURES:
        raise ValueError(f"failure = {failure!r} is not None or one of {sorted(FAILURES)}")
    return failure


def failure_counts(failures: Iterable) -> dict:
    """How many runs ended how: ``{"ok": n, "ball_lost": n, "controller": n}`` (every name,
    zeros included) from an iterable of ``failure`` values (None counts as "ok")."""
    counts = {"ok": 0, **{name: 0 for name in FAILURES}}
    for f in failures:
        counts["ok" if check_failure(f) is None else f] += 1
    return counts
