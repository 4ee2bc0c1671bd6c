"""Checks of public parameters: each returns the cleaned value or raises a ValueError that
names the parameter and the bad value. Shared by the Scene and the builders."""
import numpy as np


def vec3(value, what):
    try:
        v = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ValueError(f"{what}={value!r}: expected three numbers") from None
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what}={value!r}: must be finite")
    return v


def positive(value, what, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}={value!r}: expected a number") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{what}={value!r}: must be {'>= 0' if allow_zero else '> 0'} and finite")
    return v


def count(value, what, minimum=1):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{what}={value!r}: expected an integer >= {minimum}")
    return int(value)
