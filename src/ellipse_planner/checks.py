"""Argument checks shared by the package: one public home, one wording.

Each returns the checked value (as a float array, float or int) or raises a ``ValueError``
(``TypeError`` for a wrong kind of object) that names the argument and the allowed range,
the promise the README makes for the whole public API.
"""

from __future__ import annotations

import numbers

import numpy as np

__all__ = ["check_box_params", "check_count", "finite", "nonneg", "positive"]


def nonneg(name, value):
    """``value`` as a float array, refusing NaN, negative and infinite entries."""
    arr = np.asarray(value, dtype=float)
    if np.isnan(arr).any():
        raise ValueError(f"{name} must not be NaN (got {value!r})")
    if (arr < 0).any():
        raise ValueError(f"{name} must be >= 0 (got {value!r})")
    if np.isinf(arr).any():
        raise ValueError(f"{name} must be finite (got {value!r})")
    return arr


def finite(name, value):
    """``value`` as a float array, refusing NaN and infinite entries."""
    arr = np.asarray(value, dtype=float)
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (got {value!r})")
    return arr


def positive(name, value):
    """``value`` as a float, refusing anything but a finite number > 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number > 0 (got {value!r})")
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0 (got {value!r})")
    return value


def check_count(name, value, minimum=1):
    """``value`` as an int, refusing non-integers and values below ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or int(value) != value:
        raise ValueError(f"{name} must be an integer >= {minimum} (got {value!r})")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum} (got {value!r})")
    return int(value)


def check_box_params(a, b, theta, h, k, theta_bound):
    """The §3.1 parameters as float arrays: ``a, b, h, k, theta_bound >= 0``, ``theta`` finite."""
    return (
        nonneg("a", a),
        nonneg("b", b),
        finite("theta", theta),
        nonneg("h", h),
        nonneg("k", k),
        nonneg("theta_bound", theta_bound),
    )
