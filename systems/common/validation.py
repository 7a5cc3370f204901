"""Argument checks shared by every parameter class: clear ``ValueError`` before anything runs."""
from __future__ import annotations

import math
from numbers import Integral, Real


def require_finite(name: str, value) -> float:
    """``value`` as float; ``ValueError`` naming ``name`` when it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, Real):
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} = {value!r} is not a real number") from None
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} must be finite")
    return value


def require_range(name: str, value, lo=None, hi=None, *, lo_open=False, hi_open=False) -> float:
    """Check ``lo <(=) value <(=) hi``; the error names the parameter, its value and the range."""
    value = require_finite(name, value)
    ok = True
    if lo is not None:
        ok &= value > lo if lo_open else value >= lo
    if hi is not None:
        ok &= value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        if lo is None:
            left = "("
        if hi is None:
            right = ")"
        raise ValueError(f"{name} = {value!r} is outside the valid range {left}{lo_s}, {hi_s}{right}")
    return value


def require_positive(name: str, value) -> float:
    return require_range(name, value, 0.0, None, lo_open=True)


def require_int(name: str, value, lo=None, hi=None) -> int:
    """``value`` as int; ``ValueError`` naming ``name`` when it is not an integer in [lo, hi]."""
    if isinstance(value, bool) or not (isinstance(value, Integral) or (isinstance(value, Real) and float(value).is_integer())):
        raise ValueError(f"{name} = {value!r} must be an integer")
    value = int(value)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        lo_s = "-inf" if lo is None else str(lo)
        hi_s = "inf" if hi is None else str(hi)
        raise ValueError(f"{name} = {value!r} is outside the valid range [{lo_s}, {hi_s}]")
    return value
