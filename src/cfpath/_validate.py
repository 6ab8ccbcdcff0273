"""Argument checks shared by the modules: one message format for every number, vector and point.

Numbers are Python/NumPy reals only: strings (``"10"``), booleans and complex values are refused, not converted.
Every refusal is an :class:`~cfpath.errors.InvalidArgument` (a ``ValueError``) naming the argument.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import InvalidArgument

__all__ = ["MAX_COORDINATE", "MIN_STEP", "finite_time", "per_joint", "point", "positive", "real_array"]

#: Largest coordinate [m] accepted for a position in a scene (obstacle centres, mesh vertices): 1 km.
MAX_COORDINATE = 1.0e3

#: Smallest time step [s] accepted for a control step or a window period: 1 µs.
MIN_STEP = 1.0e-6


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def real_array(value, what: str, unit: str = "") -> np.ndarray:
    """``value`` as a float array, refusing strings, booleans, complex numbers and other non-numbers.

    Raises:
        InvalidArgument: Naming ``what`` and the value.
    """
    suffix = f" [{unit}]" if unit else ""
    if isinstance(value, (str, bytes)):
        raise InvalidArgument(f"{what} must be numbers{suffix}, got the string {value!r}", argument=what)
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        raise InvalidArgument(f"{what} must be numbers{suffix}, got {value!r}", argument=what) from None
    if raw.dtype.kind not in "iuf":
        if raw.dtype.kind == "O" and all(_is_real(v) for v in raw.reshape(-1)):
            raw = raw.astype(float)
        else:
            kind = {"c": "complex numbers", "b": "booleans", "U": "strings", "S": "strings"}.get(raw.dtype.kind)
            got = f"{kind} {value!r}" if kind else repr(value)
            raise InvalidArgument(f"{what} must be real numbers{suffix}, got {got}", argument=what)
    return np.array(raw, dtype=float)


def per_joint(value, nq: int, what: str, unit: str, *, nonnegative: bool = False, names=None) -> np.ndarray:
    """A scalar or ``(nq,)`` value as a read-only finite ``(nq,)`` vector (scalars are broadcast).

    ``names`` (the joint names) lets the message name the joint instead of its index.

    Raises:
        InvalidArgument: Naming ``what``, the offending entry and its unit.
    """
    try:
        arr = real_array(value, what, unit)
    except InvalidArgument:
        raise InvalidArgument(f"{what} must be a number or {nq} numbers [{unit}], got {value!r}", argument=what) from None
    if arr.ndim == 0:
        arr = np.full(nq, float(arr))
    if arr.shape != (nq,):
        raise InvalidArgument(f"{what} must be a scalar or have shape ({nq},) [{unit}], got shape {arr.shape}",
                              argument=what)
    bad = ~np.isfinite(arr) | ((arr < 0.0) if nonnegative else False)
    if np.any(bad):
        j = int(np.flatnonzero(bad)[0])
        need = "finite and >= 0" if nonnegative else "finite"
        where = f"{what} of joint {names[j]}" if names is not None and len(names) == nq else f"{what}[{j}]"
        raise InvalidArgument(f"{where} = {arr[j]} [{unit}]; must be {need}", argument=what)
    arr.setflags(write=False)
    return arr


def positive(value, what: str, unit: str = "", *, allow_zero: bool = False, minimum: float | None = None) -> float:
    """A finite real number > 0 (or >= 0 with ``allow_zero``, or >= ``minimum``) as a float.

    Strings, booleans and complex numbers are not numbers here.

    Raises:
        InvalidArgument: Naming ``what``, the bound, the unit and the value.
    """
    op = ">=" if allow_zero else ">"
    suffix = f" [{unit}]" if unit else ""
    if not _is_real(value) and not (isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"):
        raise InvalidArgument(f"{what} must be a real number {op} 0{suffix}, got {value!r}", argument=what)
    x = float(value)
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise InvalidArgument(f"{what} must be a finite number {op} 0{suffix}, got {value!r}", argument=what)
    if minimum is not None and x < minimum:
        raise InvalidArgument(f"{what} = {value!r}{suffix} is below the smallest accepted {minimum:g}{suffix}",
                              argument=what)
    return x


def finite_time(value, what: str) -> float:
    """A finite real time of any sign [s] as a float (a clock reading: ``t0``, the moving obstacles' ``t``).

    Raises:
        InvalidArgument: Naming ``what`` and the value.
    """
    real = _is_real(value) or (isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf")
    if not real or not math.isfinite(float(value)):
        raise InvalidArgument(f"{what} must be a finite time [s], got {value!r}", argument=what)
    return float(value)


def point(value, what: str) -> np.ndarray:
    """A position ``(3,)`` [m] with finite coordinates within ±:data:`MAX_COORDINATE`, read-only.

    Raises:
        InvalidArgument: Naming ``what``, the value and the bound.
    """
    arr = real_array(value, what, "m")
    if arr.shape != (3,):
        raise InvalidArgument(f"{what} must be 3 numbers [m], got {value!r}", argument=what)
    if not np.isfinite(arr).all():
        raise InvalidArgument(f"{what} must be finite numbers [m], got {value!r}", argument=what)
    if np.abs(arr).max() > MAX_COORDINATE:
        raise InvalidArgument(
            f"{what} = {arr.tolist()} [m] is beyond the {MAX_COORDINATE:g} m bound on scene coordinates",
            argument=what)
    arr.setflags(write=False)
    return arr
