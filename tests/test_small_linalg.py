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


def test_failures_raise_as_numpy_linalg_does():
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        small_linalg.cholesky(-np.eye(3))
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        small_linalg.inv(np.zeros((3, 3)))
