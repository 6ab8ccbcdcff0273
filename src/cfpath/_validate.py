"""Argument checks shared by the modules: one message format for every per-joint vector."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MAX_COORDINATE", "per_joint", "positive"]

#: Largest coordinate [m] accepted for a position in a scene (obstacle centres, mesh vertices): 1 km.
MAX_COORDINATE = 1.0e3


def per_joint(value, nq: int, what: str, unit: str, *, nonnegative: bool = False) -> np.ndarray:
    """A scalar or ``(nq,)`` value as a read-only finite ``(nq,)`` vector (scalars are broadcast).

    Raises:
        ValueError: Naming ``what``, the offending entry and its unit.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number or {nq} numbers [{unit}], got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(nq, float(arr))
    if arr.shape != (nq,):
        raise ValueError(f"{what} must be a scalar or have shape ({nq},) [{unit}], got shape {arr.shape}")
    bad = ~np.isfinite(arr) | ((arr < 0.0) if nonnegative else False)
    if np.any(bad):
        j = int(np.flatnonzero(bad)[0])
        need = "finite and >= 0" if nonnegative else "finite"
        raise ValueError(f"{what}[{j}] = {arr[j]} [{unit}]; must be {need}")
    arr.setflags(write=False)
    return arr


def positive(value, what: str, unit: str = "", *, allow_zero: bool = False) -> float:
    """A finite number > 0 (or >= 0 with ``allow_zero``) as a float; booleans are not numbers here.

    Raises:
        ValueError: Naming ``what``, the bound, the unit and the value.
    """
    op = ">=" if allow_zero else ">"
    suffix = f" [{unit}]" if unit else ""
    if isinstance(value, bool):
        raise ValueError(f"{what} must be a number {op} 0{suffix}, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number {op} 0{suffix}, got {value!r}") from None
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{what} must be a finite number {op} 0{suffix}, got {value!r}")
    return x
