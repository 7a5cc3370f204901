"""Dense linear algebra on small matrices (5 x 5) for per-tick code.

``numpy.linalg.eigh``, ``cholesky`` and ``inv`` spend most of their time on a 5 x 5 matrix in
Python before and after the LAPACK call (type checks, ``errstate``, result wrapping): 6.3, 3.2
and 3.8 us against 2.8, 0.7 and 1.3 us for the gufuncs they call (``lstsq`` and ``cond``
likewise: about 15 and 10 us of Python around a few us of LAPACK). These functions call the same
gufuncs (``numpy.linalg._umath_linalg``, present in numpy 1.x and 2.x) with the same arguments,
so the results are bitwise those of ``numpy.linalg``. numpy.linalg turns a LAPACK failure, which
fills the gufunc's output with NaN, into ``LinAlgError`` through an ``errstate`` (1.5-2 us by
itself); here the failure passes numpy's default error state (a RuntimeWarning), the NaN is
detected and the numpy.linalg function re-run, which raises that error. For the matrices of the
controllers (a mass matrix, a symmetric matrix, its Cholesky factor) LAPACK does not fail.
Without those gufuncs (another numpy layout) the numpy.linalg functions are used.
"""
from __future__ import annotations

import numpy as np

try:  # the gufuncs numpy.linalg itself calls (UPLO="L" for eigh and cholesky)
    from numpy.linalg import _umath_linalg as _ul

    _EIGH, _CHOLESKY, _INV = _ul.eigh_lo, _ul.cholesky_lo, _ul.inv
    _LSTSQ, _SVD_VALUES, _SOLVE1 = _ul.lstsq, _ul.svd, _ul.solve1
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _EIGH = _CHOLESKY = _INV = _LSTSQ = _SVD_VALUES = _SOLVE1 = None  # type: ignore[assignment]  # numpy.linalg then


def _direct(gufunc, fallback, a, out_index=None):
    if gufunc is None:  # pragma: no cover
        return fallback(a)
    r = gufunc(a)
    probe = r[0] if out_index is None else r[out_index]
    if probe.flat[0] != probe.flat[0]:    # NaN: LAPACK failed (or the input held NaN)
        return fallback(a)                # raises numpy.linalg.LinAlgError (or returns NaN as numpy does)
    return r


def eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.linalg.eigh(a)`` (lower triangle): ascending eigenvalues w and eigenvectors V."""
    return _direct(_EIGH, np.linalg.eigh, a, 0)


def cholesky(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.cholesky(a)``: the lower factor L with a = L L^T."""
    return _direct(_CHOLESKY, np.linalg.cholesky, a)


def inv(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.inv(a)``."""
    return _direct(_INV, np.linalg.inv, a)


def lstsq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.lstsq(a, b, rcond=None)[0]`` for a 2-D ``a`` (m, n) and a 1-D ``b`` (m):
    the least-squares solution of least norm, singular values below eps max(m, n) times the
    largest cut (numpy's default rcond)."""
    if _LSTSQ is None:  # pragma: no cover
        return np.linalg.lstsq(a, b, rcond=None)[0]
    m, n = a.shape
    x = _LSTSQ(a, b[:, None], np.finfo(float).eps * max(m, n), signature="ddd->ddid")[0][:, 0]
    if n and x[0] != x[0]:     # NaN: LAPACK failed (or the input held NaN)
        return np.linalg.lstsq(a, b, rcond=None)[0]
    return x


def cond(a: np.ndarray) -> float:
    """``numpy.linalg.cond(a)`` (2-norm): the ratio of the largest to the smallest singular
    value (inf for a singular ``a``)."""
    if _SVD_VALUES is None:  # pragma: no cover
        return float(np.linalg.cond(a))
    s = _SVD_VALUES(a, signature="d->d")
    if s[0] != s[0]:           # NaN: LAPACK failed (or the input held NaN)
        return float(np.linalg.cond(a))
    return float(s[0] / s[-1]) if s[-1] != 0.0 else float("inf")


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.solve(a, b)`` for a square ``a`` and a 1-D ``b`` (LU with partial pivoting)."""
    if _SOLVE1 is None:  # pragma: no cover
        return np.linalg.solve(a, b)
    x = _SOLVE1(a, b, signature="dd->d")
    if x.size and x[0] != x[0]:    # NaN: singular (or the input held NaN)
        return np.linalg.solve(a, b)
    return x
