"""systems/common/solvers.py: the SNOPT-then-IPOPT policy prints nothing unless asked, and a
failed solve is returned with its status."""
import logging

import numpy as np
import pytest
from pydrake.solvers import MathematicalProgram

from systems.common.solvers import solve_with_fallback


def _infeasible_program():
    """x on two circles of radii 1 and sqrt(3) at once: no solution, both solvers fail."""
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    prog.AddCost(lambda z: (z[0] - 1) ** 2 + (z[1] - 2) ** 4, x)
    prog.AddConstraint(lambda z: np.array([z[0] ** 2 + z[1] ** 2]), [1.0], [1.0], x)
    prog.AddConstraint(lambda z: np.array([z[0] ** 2 + z[1] ** 2]), [3.0], [3.0], x)
    return prog


LIMITS = {"ipopt": {"max_iter": 5}, "snopt": {"Major iterations limit": 5}}


@pytest.mark.parametrize("prefer", ["ipopt", "snopt"])
def test_failed_solves_print_nothing_and_return_the_failure(prefer, capfd, caplog):
    caplog.set_level(logging.WARNING)
    result, used = solve_with_fallback(_infeasible_program(), np.array([0.5, 0.5]), prefer=prefer, options=LIMITS)
    out, err = capfd.readouterr()
    assert not result.is_success() and used in ("snopt", "ipopt")
    assert out == "" and err == ""
    assert not [r for r in caplog.records if r.name == "drake"]


def test_output_of_the_solver_itself_is_dropped(capfd):
    """What the solver's native code writes to file descriptor 1 during a quiet solve (SNOPT's
    "XXX Singular basis" lines) is dropped: here a constraint that writes there itself; Python's
    own print before the solve arrives. (SNOPT's lines are buffered by its Fortran runtime, which
    the solve flushes before fd 1 is restored: without that, a hopeless online trial, human-like
    seed 2, printed 14 of them at exit; with it none.)"""
    import os

    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")

    def circle(z):
        os.write(1, b"XXX from inside the solve\n")
        return np.array([z[0] ** 2 + z[1] ** 2])

    prog.AddCost(lambda z: (z[0] - 1) ** 2 + (z[1] - 2) ** 2, x)
    prog.AddConstraint(circle, [1.0], [1.0], x)
    print("before the solve")
    for prefer in ("snopt", "ipopt"):
        result, _ = solve_with_fallback(prog, np.array([0.5, 0.5]), prefer=prefer)
        assert result.is_success()
    out, err = capfd.readouterr()
    assert out == "before the solve\n" and err == ""


def test_verbose_prints_the_solver_log(capfd):
    solve_with_fallback(_infeasible_program(), np.array([0.5, 0.5]), prefer="ipopt",
                        options={"ipopt": {"max_iter": 5}}, verbose=True)
    out, _ = capfd.readouterr()
    assert "Number of Iterations" in out   # IPOPT's own report, on file descriptor 1


def test_a_feasible_program_is_solved_quietly(capfd):
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    prog.AddCost(lambda z: (z[0] - 1) ** 2 + (z[1] - 2) ** 2, x)
    prog.AddConstraint(lambda z: np.array([z[0] ** 2 + z[1] ** 2]), [1.0], [1.0], x)
    result, _ = solve_with_fallback(prog, np.array([0.5, 0.5]), prefer="ipopt")
    assert result.is_success()
    np.testing.assert_allclose(result.GetSolution(x), np.array([1.0, 2.0]) / np.sqrt(5.0), atol=1e-6)
    assert capfd.readouterr() == ("", "")


def test_unknown_solver_and_options():
    with pytest.raises(ValueError, match="solver"):
        solve_with_fallback(_infeasible_program(), prefer="gurobi")
    with pytest.raises(ValueError, match="options"):
        solve_with_fallback(_infeasible_program(), options={"knitro": {}})
