"""Named failures of run results: the one documented set of names for every subject.

A run result that can fail carries ``failure``: None when the run did what it was asked to do,
else one of the names of ``FAILURES``; and ``reason``: the detail in words (an exception's
message, the solver status, the limit that was violated, where the ball ended), None on
success. A failure is an outcome of the run, not an error of its arguments: bad arguments still
raise ``ValueError`` before anything is simulated, and a failure of the simulation itself (an
event search at its iteration cap) raises, naming the run. Statistics count each name on its own
(``failure_counts``): a lost ball (physics) is never folded into a controller or planner failure
(numerics), nor a throw that nothing could catch into a planner's failure.

Names:

``"ball_lost"`` (``BALL_LOST``)
    Dribbling: the ball left the hand for good: no hand contact for more than two nominal cycles
    after a contact, or no first contact by the end of the ramp-in plus three cycles
    (``diagrams.dribbling.arm.lost_ball_monitor``); for the 1-DoF run also a ball that came to
    rest on the floor. The dribbling results keep ``ball_lost`` (True exactly for this failure).
    Catching: a throw that a plan could have caught (not ``"infeasible_throw"``) was not caught
    although a plan was followed (the offline plan, or an in-flight re-plan that was put into
    use): the ball missed the box or bounced out. In the relative 1-D model (Table III of [C]): the impacts did
    not accumulate within P3 (goal (29)), or the ball rose above h_max after P3.
``"controller"`` (``CONTROLLER``)
    The controller could not compute a command and the run stopped there: ESP / ESP+ did not
    solve its fixed point (38) of [E] (``systems.elastic.esp.EtaSolverError``). The ball was not
    lost: ``ball_lost`` is False and ``lost_time`` NaN.
``"planner_failed"`` (``PLANNER_FAILED``)
    The in-flight catch planner put no plan into use although one exists: P3 (42) of [C] has a
    feasible solution for the true release (decided as for ``"infeasible_throw"``), but every
    re-plan failed (the solver stopped at its in-flight iteration limit from the estimate, a
    corrected P2 or P4 exceeded a limit of (43), the switch would have come too late) or none was
    made.
``"infeasible_throw"`` (``INFEASIBLE_THROW``)
    No plan can catch this throw within the limits: P3 (42) for the true release has no solution
    within Table I's limits and Table II's bounds of [C]. Decided by the offline solver (SNOPT,
    IPOPT as fallback, ``systems.catching.settings.MAX_ITERATIONS`` iterations each), started from
    the nominal plan and from the default initial guess: neither finds a feasible plan. Checked
    for every trial of the online route (offline plan and re-planning alike) whose ball was not
    caught, and it takes precedence: a re-plan made from a noisy estimate of such a throw may be
    put into use, the ball is still counted here, not as lost. The Table III routes plan for the
    set's own x(0) and never have it.

``"unreachable"`` (``UNREACHABLE``)
    3-D arm catch: no point of the predicted ball path can be caught by the 7-DoF arm within its
    workspace and its joint position, velocity, acceleration and torque limits (the arm planner's
    verdict, ``systems.catching.arm_planner``). Reported before the ball arrives; the arm is not
    sent after the ball.
``"planner"`` (``PLANNER``)
    3-D arm catch: a reachable catch point exists but the arm planner's program (P2-P3-P4) did
    not solve (its solver status and violated constraints are the reason) and no plan was in use
    when the ball arrived, or the plan in use was made for an earlier estimate (the nominal plan),
    the last re-plan for the throw as seen failed, and the ball never came to rest in that plan's
    box (missed it, or met its rim or walls and fell or bounced off).
``"bounced_out"`` (``BOUNCED_OUT``)
    3-D arm catch: the ball touched the box while a plan was followed (the last re-plan, if any,
    accepted) but never came to rest in it: it left over a wall or the rim, or was still bouncing at the end of P4 (the Zeno goal
    (29) of [C] failed).
``"dropped"`` (``DROPPED``)
    3-D arm catch: a plan was followed and the ball did not bounce out, yet it does not rest in
    the box at the end: it missed the box altogether (no contact) though the last re-plan had
    succeeded, or it came to rest and then
    left the box while the box decelerated (P4) or afterwards.

Which result can end how (``DRIBBLING``, ``CATCHING``): the 1-DoF dribbling run
(``diagrams.dribbling.one_dof``) and the ideal-hand and LWR arm runs (``diagrams.dribbling.arm``):
``"ball_lost"``; the elastic-arm run (``diagrams.dribbling.elastic_arm``): ``"ball_lost"`` or
``"controller"``; the ESP experiments (``diagrams.esp.experiments``): ``"controller"``. The
acceleration-observer study (``diagrams.dribbling.observer_study``) has no ball and no iterative
controller: it cannot fail. ``OnlineCatchResult`` (``diagrams.catching.online``) and the online
Monte Carlo route: ``"ball_lost"``, ``"planner_failed"`` or ``"infeasible_throw"``;
``ArmCatchResult`` (``diagrams.catching.arm3d``): ``"unreachable"``, ``"planner"``,
``"bounced_out"`` or ``"dropped"`` (``ARM_CATCHING``);
``ThrowCatchResult`` (``diagrams.catching.throw_and_catch``) and the relative and full Monte Carlo
routes (``diagrams.catching.monte_carlo``): ``"ball_lost"``.

Papers: [E] Keppler et al., ESP control, T-RO 2018; [C] Schill & Buss, robust ballistic catching,
T-RO 2018.
"""
from __future__ import annotations

from collections.abc import Iterable

BALL_LOST = "ball_lost"
CONTROLLER = "controller"
PLANNER_FAILED = "planner_failed"
INFEASIBLE_THROW = "infeasible_throw"
UNREACHABLE = "unreachable"
PLANNER = "planner"
BOUNCED_OUT = "bounced_out"
DROPPED = "dropped"

#: Every failure name with what it means (module docstring), in the order tables list them.
FAILURES = {
    BALL_LOST: "the ball was lost: it left the hand for good (dribbling), or was not caught on a feasible plan "
               "(catching)",
    CONTROLLER: "the controller could not compute a command (ESP's fixed point (38) not solved); the run stopped",
    PLANNER_FAILED: "the catch planner put no plan into use although a feasible plan exists for the throw",
    INFEASIBLE_THROW: "no plan within the limits can catch this throw",
    UNREACHABLE: "no point of the predicted ball path is within the 7-DoF arm's reach and limits (3-D catch)",
    PLANNER: "a reachable catch exists but the arm planner's program did not solve (3-D catch)",
    BOUNCED_OUT: "the ball touched the box and never came to rest in it (3-D catch)",
    DROPPED: "the ball missed the box, or rested in it and fell out during or after braking (3-D catch)",
}

#: The names a dribbling or ESP run can end with, and those of a (planar) catching run.
DRIBBLING = (BALL_LOST, CONTROLLER)
CATCHING = (BALL_LOST, PLANNER_FAILED, INFEASIBLE_THROW)
#: The names a 3-D arm catch (``diagrams.catching.arm3d``) can end with.
ARM_CATCHING = (UNREACHABLE, PLANNER, BOUNCED_OUT, DROPPED)

#: Short labels of the table columns.
LABELS = {BALL_LOST: "lost", CONTROLLER: "controller", PLANNER_FAILED: "planner", INFEASIBLE_THROW: "infeasible",
          UNREACHABLE: "unreachable", PLANNER: "arm planner", BOUNCED_OUT: "bounced out", DROPPED: "dropped"}


def check_failure(failure: str | None, names: Iterable[str] = tuple(FAILURES)) -> str | None:
    """``failure`` if it is None or one of ``names`` (default: every documented name), else
    ``ValueError`` naming the valid ones."""
    names = tuple(names)
    if failure is not None and failure not in names:
        raise ValueError(f"failure = {failure!r} is not None or one of {sorted(names)}")
    return failure


def failure_counts(failures: Iterable, names: Iterable = tuple(FAILURES)) -> dict:
    """How many runs ended how: ``{"ok": n, name: n, ...}`` for every name of ``names`` (zeros
    included) from an iterable of ``failure`` values (None counts as "ok"); ``ValueError`` for a
    name outside ``names``."""
    names = tuple(names)
    counts = {"ok": 0, **{name: 0 for name in names}}
    for f in failures:
        counts["ok" if check_failure(f, names) is None else f] += 1
    return counts


def failure_summary(counts: dict) -> str:
    """'lost 3, planner 1, infeasible 0' for the failure names of ``failure_counts`` (not "ok")."""
    return ", ".join(f"{LABELS[k]} {v}" for k, v in counts.items() if k != "ok")
