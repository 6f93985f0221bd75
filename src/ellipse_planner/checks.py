"""Argument checks shared by the package: one public home, one wording.

Each returns the checked value (as a float array, float, int or Generator) or raises a
``ValueError`` (``TypeError`` for a wrong kind of object) whose message starts with the
argument's name and gives the allowed range, the promise the README makes for the whole
public API.  Numbers are real numbers (Python's, numpy's, ``fractions.Fraction``...) or arrays
of them: a string, a boolean or a complex number is refused rather than converted, since
``float("5")``, ``True == 1`` and dropping an imaginary part all hide a caller's mistake.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = [
    "MAX_MAGNITUDE",
    "bound_number",
    "broadcast_shapes",
    "check_box_params",
    "check_count",
    "check_rng",
    "finite",
    "lookup",
    "nonneg",
    "nonneg_number",
    "positive",
    "real_array",
    "register",
]


# Largest |value| of any number in a scenario file and of an obstacle's semi-axes and
# uncertainty, whatever its unit ([length], [s], [rad], [deg], [rad/s]).  Squares and products
# of a few such numbers (1e12, 1e24) stay far below float overflow (1.8e308), so the boxes,
# the objective and the certificate's speed bounds never overflow.
MAX_MAGNITUDE = 1e6


def clip(text, limit=40):
    """``text`` cut to ``limit`` characters (``...`` at the end), so that a pasted 5000-digit
    value is not echoed whole in an error message."""
    text = str(text)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def show(value, limit=60):
    """``repr(value)`` for a one-line message, cut by :func:`clip`."""
    return clip(repr(value), limit)


def _is_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def real_array(name, value):
    """``value`` as a float array, refusing anything but real numbers (a TypeError)."""
    try:
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError):  # ragged nested sequences, objects numpy cannot take
        raise TypeError(f"{name} must be a real number or an array of real numbers "
                        f"(got {type(value).__name__})") from None
    kind = arr.dtype.kind
    if kind == "O" and all(_is_real(v) for v in arr.flat):
        kind = "f"  # e.g. Fractions, or Python ints too large for int64
    if kind not in "iuf":
        shown = repr(value) if arr.size <= 8 else f"an array of dtype {arr.dtype}"
        raise TypeError(f"{name} must be a real number or an array of real numbers "
                        f"(got {shown})")
    return arr.astype(float, copy=False)


def nonneg(name, value):
    """``value`` as a float array, refusing NaN, negative and infinite entries."""
    arr = real_array(name, value)
    if np.isnan(arr).any():
        raise ValueError(f"{name} must not be NaN (got {value!r})")
    if (arr < 0).any():
        raise ValueError(f"{name} must be >= 0 (got {value!r})")
    if np.isinf(arr).any():
        raise ValueError(f"{name} must be finite (got {value!r})")
    return arr


def finite(name, value):
    """``value`` as a float array, refusing NaN and infinite entries."""
    arr = real_array(name, value)
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (got {value!r})")
    return arr


def _real_number(name, value, what):
    if not _is_real(value) and not (isinstance(value, np.ndarray) and value.ndim == 0
                                    and value.dtype.kind in "iuf"):
        raise TypeError(f"{name} must be {what} (got {value!r})")
    return float(value)


def nonneg_number(name, value, *, allow_inf=False):
    """``value`` as a float, refusing anything but one finite real number >= 0 (or
    ``inf`` too, with ``allow_inf``)."""
    out = _real_number(name, value, "a number >= 0")
    if allow_inf:
        if not out >= 0:  # NaN too
            raise ValueError(f"{name} must be a number >= 0 or inf (got {value!r})")
    elif not (np.isfinite(out) and out >= 0):
        raise ValueError(f"{name} must be a finite number >= 0 (got {value!r})")
    return out


def bound_number(name, value):
    """An uncertainty bound (or rate or cap): one finite real number in ``[0,
    MAX_MAGNITUDE]``, or a ValueError/TypeError naming ``name`` (the one check behind the
    scenario's, the gallery's and the uncertainty models' arguments)."""
    arr = np.asarray(value) if not isinstance(value, bool | np.bool_) else None
    if arr is None or arr.ndim != 0 or arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be a real number (got {value!r})")
    out = float(nonneg(name, arr))
    if out > MAX_MAGNITUDE:
        raise ValueError(f"{name} must be at most {MAX_MAGNITUDE:g} (got {value!r})")
    return out


def register(registry, name, entry, what):
    """``registry[name] = entry`` under the package's one duplicate policy: ``name`` must be a
    non-empty string that is not taken (a ValueError naming the ``what`` otherwise, never a
    silent replacement); returns ``entry``.  Every registry (safe sets, minimizers, path
    families, the gallery, uncertainty models, costs) registers through it."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a {what} needs a non-empty string name (got {name!r})")
    if name in registry:
        raise ValueError(f"{what} {name!r} is already registered")
    registry[name] = entry
    return entry


def lookup(registry, value, kind, name):
    """``value`` itself if it is a ``kind``, the registered entry for a name, or a ValueError
    naming the argument ``name`` and the registered choices (every ``get_*`` of a
    registry)."""
    if isinstance(value, kind):
        return value
    if isinstance(value, str) and value in registry:
        return registry[value]
    raise ValueError(f"{name} must be one of {tuple(registry)} (got {value!r})")


def positive(name, value):
    """``value`` as a float, refusing anything but a finite number > 0."""
    out = _real_number(name, value, "a number > 0")
    if not (np.isfinite(out) and out > 0):
        raise ValueError(f"{name} must be a finite number > 0 (got {value!r})")
    return out


def pair(name, value, what):
    """``value`` as a 2-tuple, or a ValueError saying that ``name`` must be ``what``."""
    try:
        out = tuple(value)
    except TypeError:
        out = ()
    if len(out) != 2:
        raise ValueError(f"{name} must be {what} (got {value!r})")
    return out


def check_count(name, value, minimum=1):
    """``value`` as an int, refusing non-integers and values below ``minimum``."""
    # int(inf) and int(nan) raise errors that do not name the argument, and float() of a huge
    # int overflows: only a non-integral real is tested for finiteness, before int().
    integral = isinstance(value, numbers.Integral) or (
        _is_real(value) and math.isfinite(value) and int(value) == value)
    if isinstance(value, bool | np.bool_) or not integral or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum} (got {value!r})")
    return int(value)


def check_rng(rng):
    """``numpy.random.default_rng(rng)`` for ``None``, an integer seed >= 0 or a Generator
    (returned as it is), with a message naming ``rng`` for anything else."""
    if isinstance(rng, np.random.Generator) or rng is None:
        return np.random.default_rng(rng)
    if isinstance(rng, bool) or not isinstance(rng, numbers.Integral) or rng < 0:
        raise ValueError(f"rng must be None, an integer seed >= 0 or a numpy Generator "
                         f"(got {rng!r})")
    return np.random.default_rng(int(rng))


def broadcast_shapes(**arrays):
    """The common shape of the keyword arrays, or a ValueError naming the first one that does
    not broadcast with those before it."""
    shape, names = (), []
    for name, arr in arrays.items():
        try:
            shape = np.broadcast_shapes(shape, np.shape(arr))
        except ValueError:
            raise ValueError(f"{name} of shape {np.shape(arr)} does not broadcast with "
                             f"{', '.join(names)} of shape {shape}") from None
        names.append(name)
    return shape


def check_box_params(a, b, theta, h, k, theta_bound):
    """The §3.1 parameters as float arrays: ``a, b, h, k, theta_bound >= 0``, ``theta`` finite;
    they must broadcast together."""
    params = dict(a=nonneg("a", a), b=nonneg("b", b), theta=finite("theta", theta),
                  h=nonneg("h", h), k=nonneg("k", k),
                  theta_bound=nonneg("theta_bound", theta_bound))
    broadcast_shapes(**params)
    return tuple(params.values())
