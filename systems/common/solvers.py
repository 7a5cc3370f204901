"""The one solver policy of the project's nonlinear programs: SNOPT first, IPOPT as fallback.

Every MathematicalProgram of the project (the human-dribbling fit, the P3 catch planner, the
P1/P2/P4 phase programs) is nonlinear and smooth. SNOPT (in the drake wheel) is fast from a good
initial guess; IPOPT is tried next when SNOPT fails or is not available (or first, on request).
A failed solve is returned, never hidden: the caller reports ``result.get_solution_result()``
and the violated constraints.
"""
from __future__ import annotations

from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions

SOLVERS = ("snopt", "ipopt")


def solve_with_fallback(prog, initial_guess=None, *, prefer: str = "snopt", options: dict | None = None):
    """Solve ``prog`` with ``prefer`` and, if it fails, the other solver.

    Args:
        prog: a ``MathematicalProgram``.
        initial_guess: decision-variable vector, or None for the program's own initial guess.
        prefer: "snopt" or "ipopt", the solver tried first.
        options: ``{"snopt": {name: value}, "ipopt": {name: value}}``, options per solver.

    Returns ``(result, solver_name)``: the first successful result, else the last one tried.
    ``RuntimeError`` if neither solver is available in this Drake build.
    """
    if prefer not in SOLVERS:
        raise ValueError(f"solver = {prefer!r} is not one of {SOLVERS}")
    options = options or {}
    unknown = set(options) - set(SOLVERS)
    if unknown:
        raise ValueError(f"options has keys {sorted(unknown)}; valid keys {SOLVERS}")
    order = [prefer] + [s for s in SOLVERS if s != prefer]
    result, used = None, None
    for name in order:
        solver = SnoptSolver() if name == "snopt" else IpoptSolver()
        if not (solver.available() and solver.enabled()):
            continue
        opts = SolverOptions()
        for key, value in options.get(name, {}).items():
            opts.SetOption(solver.solver_id(), key, value)
        result, used = solver.Solve(prog, initial_guess, opts), name
        if result.is_success():
            break
    if result is None:
        raise RuntimeError("neither SNOPT nor IPOPT is available in this Drake build")
    return result, used
