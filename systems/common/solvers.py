"""The one solver policy of the project's nonlinear programs: SNOPT first, IPOPT as fallback.

Every MathematicalProgram of the project (the human-dribbling fit, the P3 catch planner, the
P1/P2/P4 phase programs) is nonlinear and smooth. SNOPT (in the drake wheel) is fast from a good
initial guess; IPOPT is tried next when SNOPT fails or is not available (or first, on request).
A failed solve is returned, never hidden: the caller reports ``result.get_solution_result()``
and the violated constraints.

Quiet unless asked. A Monte Carlo run solves thousands of programs, so a solve writes nothing to
stdout or stderr by default: IPOPT gets ``print_level`` 0 and ``sb`` = "yes" (no banner), SNOPT
print levels 0, and Drake's warning that IPOPT stopped at its iteration limit (a status the
caller receives in the result) goes to this module's logger at DEBUG level instead of the
``drake`` logger. SNOPT still writes some messages to file descriptor 1 whatever its options
("XXX Singular basis after 40 factorization attempts", seen in Monte Carlo logs), so file
descriptor 1 points to /dev/null during a quiet solve (Python's own ``sys.stdout`` is flushed
before and keeps its buffer; a thread that writes to fd 1 during a solve loses that output). ``verbose=True`` lets both solvers print their iteration logs to the
console (Drake's ``CommonSolverOption.kPrintToConsole``) and keeps Drake's warnings. No time
limit is set on either solver: a result never depends on how fast the machine is (iteration
limits, which count work, bound the solves).
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import os
import sys
from collections.abc import Callable
from pathlib import Path

from numpy.typing import ArrayLike
from pydrake.solvers import (
    CommonSolverOption,
    IpoptSolver,
    MathematicalProgram,
    MathematicalProgramResult,
    SnoptSolver,
    SolverOptions,
)

SOLVERS = ("snopt", "ipopt")
_log = logging.getLogger(__name__)

#: Options that keep each solver silent (``verbose=False``); the caller's options come after them.
QUIET_OPTIONS: dict[str, dict[str, object]] = {"snopt": {"Major print level": 0, "Minor print level": 0},
                 "ipopt": {"print_level": 0, "sb": "yes"}}


class _DrakeSolverNotes(logging.Filter):
    """Moves Drake's per-solve solver warnings (e.g. "IPOPT terminated after exceeding the
    maximum iteration limit") from the ``drake`` logger to this module's DEBUG log."""

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        if message.startswith(("IPOPT terminated", "SNOPT")):
            _log.debug("solver note: %s", message)
            return False
        return True


def _native_flushers() -> list:
    """Functions that flush the buffered output of the solvers' native code: C stdio and the
    Fortran runtime SNOPT is built with (drake wheels bundle their libgfortran). Without them
    SNOPT's buffered lines would reach the terminal at the next flush or at exit, after fd 1 is
    restored."""
    out: list[Callable[[], object]] = []
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None)
        out.append(lambda: libc.fflush(None))
    import pydrake

    root = Path(pydrake.__file__).resolve().parent
    for lib in sorted((root.parent / "drake.libs").glob("libgfortran*.so*")) + sorted(root.glob("lib/libgfortran*.so*")):
        with contextlib.suppress(OSError, AttributeError):
            flush = ctypes.CDLL(str(lib))._gfortran_flush_i4
            flush.argtypes = [ctypes.c_void_p]
            out.append(functools.partial(flush, None))   # FLUSH of every unit
            break
    return out


_FLUSHERS: list | None = None


def _flush_native() -> None:
    global _FLUSHERS
    if _FLUSHERS is None:
        _FLUSHERS = _native_flushers()
    for f in _FLUSHERS:
        f()


@contextlib.contextmanager
def _stdout_to_devnull():
    """File descriptor 1 redirected to /dev/null (the solvers' own C/Fortran output, flushed
    before fd 1 is restored)."""
    with contextlib.suppress(AttributeError, ValueError):
        sys.stdout.flush()
    _flush_native()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        _flush_native()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


@contextlib.contextmanager
def _quiet_drake_log():
    drake_log, note = logging.getLogger("drake"), _DrakeSolverNotes()
    drake_log.addFilter(note)
    try:
        yield
    finally:
        drake_log.removeFilter(note)


def solve_with_fallback(prog: MathematicalProgram, initial_guess: ArrayLike | None = None, *, prefer: str = "snopt",
                        options: dict[str, dict[str, object]] | None = None,
                        verbose: bool = False, only: bool = False) -> tuple[MathematicalProgramResult, str]:
    """Solve ``prog`` with ``prefer`` and, if it fails, the other solver (not with ``only``).

    Args:
        prog: a ``MathematicalProgram``.
        initial_guess: decision-variable vector, or None for the program's own initial guess.
        prefer: "snopt" or "ipopt", the solver tried first.
        options: ``{"snopt": {name: value}, "ipopt": {name: value}}``, options per solver.
        verbose: print the solvers' logs to the console (default: nothing is printed, see the
            module docstring).
        only: try ``prefer`` alone (no fallback: a bounded solve).

    Returns ``(result, solver_name)``: the first successful result, else the last one tried.
    ``RuntimeError`` if neither solver is available in this Drake build.
    """
    if prefer not in SOLVERS:
        raise ValueError(f"solver = {prefer!r} is not one of {SOLVERS}")
    options = options or {}
    unknown = set(options) - set(SOLVERS)
    if unknown:
        raise ValueError(f"options has keys {sorted(unknown)}; valid keys {SOLVERS}")
    order = [prefer] + ([] if only else [s for s in SOLVERS if s != prefer])
    result, used = None, None
    for name in order:
        solver = SnoptSolver() if name == "snopt" else IpoptSolver()
        if not (solver.available() and solver.enabled()):
            continue
        opts = SolverOptions()
        if verbose:
            opts.SetOption(CommonSolverOption.kPrintToConsole, 1)
        for key, value in {**({} if verbose else QUIET_OPTIONS[name]), **options.get(name, {})}.items():
            opts.SetOption(solver.solver_id(), key, value)
        with contextlib.ExitStack() as quiet:
            if not verbose:
                quiet.enter_context(_quiet_drake_log())
                quiet.enter_context(_stdout_to_devnull())
            result, used = solver.Solve(prog, initial_guess, opts), name
        _log.debug("%s: %s", name, result.get_solution_result())
        if result.is_success():
            break
    if result is None or used is None:
        raise RuntimeError("neither SNOPT nor IPOPT is available in this Drake build")
    return result, used
