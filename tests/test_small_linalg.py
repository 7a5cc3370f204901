"""systems.common.small_linalg: numpy.linalg's gufuncs called directly give numpy.linalg's results
bitwise and its errors."""
import numpy as np
import pytest

from systems.common import small_linalg


@pytest.mark.parametrize("order", ["C", "F"])
def test_bitwise_equal_to_numpy_linalg(order):
    rng = np.random.default_rng(3)
    for _ in range(20):
        A = rng.normal(size=(5, 5))
        S = np.asarray(A @ A.T + 0.1 * np.eye(5), order=order)   # Drake hands out column-major arrays
        w, V = small_linalg.eigh(S)
        w0, V0 = np.linalg.eigh(S)
        np.testing.assert_array_equal(w, w0)
        np.testing.assert_array_equal(V, V0)
        L = small_linalg.cholesky(S)
        np.testing.assert_array_equal(L, np.linalg.cholesky(S))
        np.testing.assert_array_equal(small_linalg.inv(L), np.linalg.inv(L))
        for a in (np.asarray(A, order=order), np.asarray(rng.normal(size=(6, 5)), order=order),
                  np.asarray(rng.normal(size=(5, 7)), order=order)):
            b = rng.normal(size=a.shape[0])
            np.testing.assert_array_equal(small_linalg.lstsq(a, b), np.linalg.lstsq(a, b, rcond=None)[0])
            assert small_linalg.cond(a) == np.linalg.cond(a)
        b = rng.normal(size=5)
        for a in (S, np.asarray(A, order=order)):     # symmetric and not
            np.testing.assert_array_equal(small_linalg.solve(a, b), np.linalg.solve(a, b))


def test_rank_deficient_least_squares_and_singular_condition():
    """A rank-deficient system gets numpy's least-norm solution; a singular matrix has cond inf."""
    J = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(small_linalg.lstsq(J, b), np.linalg.lstsq(J, b, rcond=None)[0])
    np.testing.assert_array_equal(small_linalg.lstsq(J, b), [1.0, 2.0, 0.0])
    assert small_linalg.cond(J) == np.inf
    J[2, 2] = 1e-17     # below numpy's default cut eps max(m, n): treated as zero as well
    np.testing.assert_array_equal(small_linalg.lstsq(J, b), [1.0, 2.0, 0.0])


def test_failures_raise_as_numpy_linalg_does():
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        small_linalg.cholesky(-np.eye(3))
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        small_linalg.inv(np.zeros((3, 3)))
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        small_linalg.solve(np.zeros((3, 3)), np.ones(3))
