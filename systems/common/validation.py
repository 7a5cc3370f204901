"""Argument checks shared by every parameter class: clear ``ValueError`` before anything runs."""
from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Container, Iterable
from numbers import Integral, Real
from typing import Any

import numpy as np


def require_finite(name: str, value: object) -> float:
    """``value`` as float; ``ValueError`` naming ``name`` when it is not a finite real number.

    A real number is an int or float (numpy's included) or a 0-d numeric array; booleans and
    strings are refused, also numeric ones ("1.5"): a string where a number belongs is a
    mistake upstream, not a value."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real):
        raise ValueError(f"{name} = {value!r} is not a real number")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} must be finite")
    return value


def require_range(name: str, value: object, lo: float | None = None, hi: float | None = None, *,
                  lo_open: bool = False, hi_open: bool = False, lo_name: str | None = None,
                  hi_name: str | None = None) -> float:
    """Check ``lo <(=) value <(=) hi``; the error names the parameter, its value and the range.

    ``lo_name`` / ``hi_name`` name a bound that is another parameter (the range then reads
    ``[LuGreParams.mu_c = 0.8, inf)``), so the message names both fields of the relation."""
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
        if lo_name is not None and lo is not None:
            lo_s = f"{lo_name} = {lo_s}"
        if hi_name is not None and hi is not None:
            hi_s = f"{hi_name} = {hi_s}"
        if lo is None:
            left = "("
        if hi is None:
            right = ")"
        raise ValueError(f"{name} = {value!r} is outside the valid range {left}{lo_s}, {hi_s}{right}")
    return value


def require_positive(name: str, value: object) -> float:
    return require_range(name, value, 0.0, None, lo_open=True)


def require_int(name: str, value: object, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as int; ``ValueError`` naming ``name`` when it is not an integer in [lo, hi]."""
    if isinstance(value, bool) or not (isinstance(value, Integral) or (isinstance(value, Real) and float(value).is_integer())):
        raise ValueError(f"{name} = {value!r} must be an integer")
    n = int(typing.cast(typing.SupportsInt, value))   # an Integral or an integral Real (checked above)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        lo_s = "-inf" if lo is None else str(lo)
        hi_s = "inf" if hi is None else str(hi)
        raise ValueError(f"{name} = {n!r} is outside the valid range [{lo_s}, {hi_s}]")
    return n


def require_bool(name: str, value: object) -> bool:
    """``value`` as bool; ``ValueError`` naming ``name`` unless it is ``True`` or ``False``
    (no truthiness: ``"no"``, ``0`` or ``None`` are refused)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name} = {value!r} must be true or false")


def require_choice(name: str, value: object, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices``; ``ValueError`` naming ``name`` and the choices otherwise."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} = {value!r} is not one of {choices}")
    return value


def real_array(name: str, value: object) -> np.ndarray:
    """``value`` (a real number or a nesting of sequences of them) as a float array;
    ``ValueError`` naming ``name`` when it holds anything else: strings (also numeric ones),
    None, booleans, mappings, ragged nestings. Finiteness and shape are the caller's checks."""
    if value is None or isinstance(value, (str, bytes, dict, set, bool, np.bool_)):
        raise ValueError(f"{name} = {value!r} is not a real number or an array of real numbers")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):   # ragged nestings
        raise ValueError(f"{name} = {value!r} is not a real number or a regular array of real numbers") from None
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"{name} = {value!r} is not a real number or an array of real numbers")
    return raw.astype(float)


def require_vector(name: str, value: object, size: int | None = None, lo: float | None = None,
                   hi: float | None = None, *, lo_open: bool = False, hi_open: bool = False,
                   allow_inf: bool = False) -> np.ndarray:
    """``value`` as a 1-D float array of ``size`` finite entries (any size if None) in the range
    ``lo <(=) v <(=) hi``; ``ValueError`` naming ``name``, the value and the valid range."""
    v = real_array(name, value)
    if v.ndim != 1:
        raise ValueError(f"{name} = {value!r} must be a flat sequence of numbers")
    if size is not None and v.size != size:
        raise ValueError(f"{name} = {value!r} must have {size} entries, has {v.size}")
    bad = np.isnan(v) | (np.isinf(v) if not allow_inf else np.isneginf(v))
    if bad.any():
        raise ValueError(f"{name} = {value!r} must be finite{' (or inf)' if allow_inf else ''}")
    for i, x in enumerate(v):
        if (lo is not None or hi is not None) and not (allow_inf and x == math.inf):
            require_range(f"{name}[{i}]", x, lo, hi, lo_open=lo_open, hi_open=hi_open)
    return v


# ---- typed fields of the parameter dataclasses --------------------------------------------------

#: The magnitudes a parameter (SI units) may have, zero apart: beyond them the products,
#: quotients and cubes of two parameters (sqrt(K_H / m_B), b h^3 / 12, 1 / rate) leave the range
#: of doubles, and a model would compute inf or NaN from a "valid" object.
MAX_MAGNITUDE = 1e100
MIN_MAGNITUDE = 1e-100


def require_magnitude(name: str, value: float) -> float:
    """``value`` unless it is non-zero and outside [MIN_MAGNITUDE, MAX_MAGNITUDE] in magnitude."""
    if value != 0.0 and not (MIN_MAGNITUDE <= abs(value) <= MAX_MAGNITUDE) and not math.isinf(value):
        raise ValueError(f"{name} = {value!r} is outside the magnitudes of a parameter in SI units: "
                         f"{MIN_MAGNITUDE:g} <= |value| <= {MAX_MAGNITUDE:g}, or 0")
    return value

def _is_union(tp: object) -> bool:
    return typing.get_origin(tp) in (typing.Union, types.UnionType)


def _normal_sequence(value):
    """A list/tuple/ndarray as nested tuples (lists and arrays converted); other values unchanged."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return tuple(_normal_sequence(v) for v in value)
    return value


def _is_sequence(value: object) -> bool:
    return isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim >= 1)


def _check_value(name: str, tp: Any, value: Any, allow_inf: bool) -> Any:
    """``value`` checked against the annotation ``tp`` and normalised (see ``check_fields``)."""
    if _is_union(tp):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(typing.get_args(tp)):
            return None
        errors = []
        for a in args:   # the first member that accepts the value (float | tuple[float, ...] ...)
            try:
                return _check_value(name, a, value, allow_inf)
            except ValueError as e:
                errors.append(str(e))
        kinds = " or ".join(getattr(a, "__name__", str(a)) for a in args)
        raise ValueError(f"{name} = {value!r} must be {kinds} ({'; '.join(errors)})")
    origin = typing.get_origin(tp)
    if tp is float:
        if allow_inf and isinstance(value, Real) and not isinstance(value, bool) and value == math.inf:
            return math.inf
        return require_magnitude(name, require_finite(name, value))
    if tp is int:
        return require_int(name, value)
    if tp is bool:
        return require_bool(name, value)
    if tp is str:
        if not isinstance(value, str):
            raise ValueError(f"{name} = {value!r} must be a string")
        return value
    if tp is tuple or origin is tuple:
        if not _is_sequence(value):
            raise ValueError(f"{name} = {value!r} must be a sequence (a tuple or list)")
        targs = typing.get_args(tp)
        if not targs:
            return _normal_sequence(value)
        if len(targs) == 2 and targs[1] is Ellipsis:
            elem = [targs[0]] * len(value)
        else:
            if len(value) != len(targs):
                raise ValueError(f"{name} = {value!r} must have {len(targs)} entries, has {len(value)}")
            elem = list(targs)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        return tuple(_check_value(f"{name}[{i}]", t, v, allow_inf) for i, (t, v) in enumerate(zip(elem, value)))
    if isinstance(tp, type) and tp not in (object,) and not issubclass(tp, np.ndarray):
        if not isinstance(value, tp):
            raise ValueError(f"{name} = {value!r} must be a {tp.__name__}")
        return value
    return value   # object, np.ndarray, Any ...: the class checks


@functools.lru_cache(maxsize=None)
def _field_types(cls: Any) -> tuple:
    hints = typing.get_type_hints(cls)
    return tuple((f.name, hints[f.name]) for f in dataclasses.fields(cls) if f.init)


def check_fields(obj: object, *, allow_inf: Container[str] = ()) -> None:
    """Check every field of the (frozen) dataclass instance ``obj`` against its annotation and
    store it normalised; ``ValueError`` naming ``Class.field``, the value and what is expected.

    ``float``: a real number (not a bool, not a string), finite (``inf`` too for the fields
    named in ``allow_inf``) and 0 or of magnitude in [1e-100, 1e100] (``require_magnitude``),
    stored as ``float``; ``int``: an integer (also an integral float),
    stored as ``int``; ``bool``: ``True``/``False`` only; ``str``: a string; a class (nested
    parameter dataclass, ``SpringCharacteristic`` ...): an instance of it; ``Optional[X]``: None
    or X; ``tuple[X, ...]`` / ``tuple[X, Y]``: a list, tuple or 1-D array whose entries are X,
    stored as a tuple; bare ``tuple``: any list/tuple/array, stored as nested tuples. Other
    annotations (``object``, arrays) are left to the class's own checks, which run after this
    one on the normalised values (ranges, lengths, relations between fields).
    """
    cls: type = type(obj)
    prefix = cls.__name__
    for fname, tp in _field_types(cls):
        value = getattr(obj, fname)
        new = _check_value(f"{prefix}.{fname}", tp, value, fname in allow_inf)
        if new is not value:
            object.__setattr__(obj, fname, new)
