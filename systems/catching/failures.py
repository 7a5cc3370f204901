"""The failure names of the catching runs, in one place (not in Schill and Buss, T-RO 2018).

Every catching result that can fail carries a field ``failure``: None when the ball was caught,
else one of the names below; ``reason`` keeps the detail (the solver status, the limit that was
violated, where the ball ended). The results: ``OnlineCatchResult`` (``diagrams.catching.online``),
``ThrowCatchResult`` (``diagrams.catching.throw_and_catch``) and the trials of every Monte Carlo
route (``diagrams.catching.monte_carlo``: relative, full, online). The statistics
(``run_success_rates``, ``online_success_table``, the markdown tables, the CLI's summaries and
``.npz`` files) count each name separately (``failure_counts``).

The names keep apart *why* the ball was not caught:

``BALL_LOST``
    A feasible plan was followed and the ball was not caught anyway: the offline plan for a throw
    that a plan could have caught, or an in-flight re-plan that was put into use; the ball is
    not at rest in the box at the end (it missed the box or bounced out). In the relative 1-D
    model (Table III): the impacts did not accumulate within P3 (goal (29)), or the ball rose
    above h_max after P3.
``PLANNER_FAILED``
    The in-flight planner put no plan into use although one exists: P3 (42) has a feasible
    solution for the true release (``INFEASIBLE_THROW`` says how that is decided), but every
    re-plan failed (the solver stopped at its in-flight iteration limit from the estimate, a
    corrected P2 or P4 exceeded a limit of (43), the switch would have come too late) or none
    was made.
``INFEASIBLE_THROW``
    No plan can catch this throw within the limits: P3 (42) for the true release has no solution
    within Table I's limits and Table II's bounds. Decided by the offline solver (SNOPT, IPOPT as
    fallback, ``settings.MAX_ITERATIONS`` iterations each), started from the nominal plan and from
    the default initial guess: neither finds a feasible plan. Used for the online route's trials
    (offline plan and re-planning alike) whose ball was not caught; the Table III routes plan
    for the set's own x(0) and never have it.

A failure of the simulation itself (an event search at its iteration cap, a planning failure of
the offline phases) is not an outcome: it raises, naming the trial.
"""
from __future__ import annotations

from collections.abc import Iterable

BALL_LOST = "ball_lost"
PLANNER_FAILED = "planner_failed"
INFEASIBLE_THROW = "infeasible_throw"
#: Every failure name, in the order the tables list them.
FAILURES = (BALL_LOST, PLANNER_FAILED, INFEASIBLE_THROW)
#: Short column labels of the tables.
LABELS = {BALL_LOST: "lost", PLANNER_FAILED: "planner", INFEASIBLE_THROW: "infeasible"}


def failure_counts(results: Iterable) -> dict:
    """{name: count} for every name of ``FAILURES`` (zeros included) over trial results
    (dicts or objects with a ``failure`` entry); ``ValueError`` for an unknown name."""
    counts = dict.fromkeys(FAILURES, 0)
    for r in results:
        f = r["failure"] if isinstance(r, dict) else r.failure
        if f is None:
            continue
        if f not in counts:
            raise ValueError(f"failure = {f!r} is not one of {FAILURES} (or None)")
        counts[f] += 1
    return counts


def failure_summary(counts: dict) -> str:
    """'lost 3, planner 1, infeasible 0' for ``failure_counts``."""
    return ", ".join(f"{LABELS[k]} {counts[k]}" for k in FAILURES)
