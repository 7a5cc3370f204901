"""systems.common.vec3.cross against numpy.cross, and the algebra of the cross product."""
import numpy as np

from systems.common.vec3 import cross


def test_cross_equals_numpy_and_is_anticommutative():
    rng = np.random.default_rng(4)
    for _ in range(200):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(cross(a, b), np.cross(a, b), rtol=0, atol=1e-14)
        np.testing.assert_allclose(cross(a, b), -cross(b, a), rtol=0, atol=1e-14)
        assert abs(cross(a, b) @ a) < 1e-12 and abs(cross(a, b) @ b) < 1e-12
    np.testing.assert_array_equal(cross([1.0, 0, 0], [0, 1.0, 0]), [0, 0, 1.0])  # right-handed
