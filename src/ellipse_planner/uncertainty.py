"""Uncertainty models: an obstacle's bounds ``h(t)``, ``k(t)``, ``Theta(t)`` and their rates.

Beyond the paper.  The paper (§3) fixes each obstacle's uncertainty once: the centre is off
by at most ``h`` along x and ``k`` along y [length], the rotation by at most ``Theta`` [rad],
the same at every time.  A robot that predicts where people or vehicles will be knows the
near future better than the far one, so its bounds grow with the look-ahead.  A model here
owns that: :meth:`Uncertainty.bounds` gives ``(h, k, Theta)`` at any times, and
:meth:`Uncertainty.rates` rigorous upper bounds on ``|dh/dt|``, ``|dk/dt|`` and
``|dTheta/dt|`` over all time, which is what a continuous-time certificate needs to bound
how fast a safe set can move (issue 20).

Models
------
- :class:`Bounded`: today's constants (rates 0).
- :class:`Growing`: ``h(t) = min(h0 + h_rate max(0, t - t_ref), h_max)``, likewise ``k`` and
  ``Theta``: the bounds at ``t_ref`` grow linearly after it, each optionally capped.
- :class:`Tabulated`: samples ``(t_i, h_i, k_i, Theta_i)``, interpolated linearly and held
  constant before the first and after the last (``numpy.interp``).

Every model is an immutable value with :meth:`~Uncertainty.scaled` (lengths and angles by a
factor) and a serialisation, :meth:`~Uncertainty.to_dict` and :func:`uncertainty_from_dict`,
whose keys are the scenario file's ``[obstacle.uncertainty]`` table (a contract: other tools
write such files): ``model = "bounded" | "growing" | "table"`` (absent: ``"bounded"``), and

- ``bounded``: ``h``, ``k``, ``theta_bound_deg``;
- ``growing``: ``h``, ``k``, ``theta_bound_deg`` (the values at ``t_ref``), ``h_rate``,
  ``k_rate`` [length/s], ``theta_bound_rate_deg`` [deg/s], ``t_ref`` [s] (default 0), and the
  optional caps ``h_max``, ``k_max``, ``theta_bound_max_deg``;
- ``table``: the arrays ``t``, ``h``, ``k``, ``theta_bound_deg``.

Angles are degrees in the file and radians in the objects.  Models are found by name in
:data:`UNCERTAINTY_MODELS`; :func:`register_uncertainty_model` adds one and refuses a name
that is taken, as the safe-set and minimizer registries do.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .checks import MAX_MAGNITUDE, bound_number, nonneg, nonneg_number, real_array, register

__all__ = ["UNCERTAINTY_MODELS", "Bounded", "Growing", "Tabulated", "Uncertainty",
           "exact_degrees", "get_uncertainty_model", "register_uncertainty_model",
           "uncertainty_from_dict"]

#: ``name -> model class`` (:func:`register_uncertainty_model`).
UNCERTAINTY_MODELS = {}


def exact_degrees(angle):
    """Degrees ``d`` with ``np.deg2rad(d) == angle`` [rad] exactly, the nearest float
    otherwise (then the file reads back within an ulp): what the files store, so that an
    angle that came from degrees is written and read back bit for bit."""
    d = float(np.rad2deg(angle))
    candidates = [d]
    for direction in (np.inf, -np.inf):
        c = d
        for _ in range(4):
            c = float(np.nextafter(c, direction))
            candidates.append(c)
    exact = [c for c in candidates if float(np.deg2rad(c)) == angle]
    return exact[0] if exact else d


def _cap(name, value, floor):
    """An optional cap: None, or a bound at least ``floor`` (the value it caps at t_ref)."""
    if value is None:
        return None
    out = bound_number(name, value)
    if out < floor:
        raise ValueError(f"{name} = {out:g} is below the value it caps at t_ref ({floor:g})")
    return out


class Uncertainty:
    """Interface of an uncertainty model (module docstring).

    A model is a frozen dataclass with a class attribute ``name`` (its ``model`` key) that
    implements :meth:`bounds` and :meth:`rates`; :meth:`scaled` and the serialisation come
    from its fields.
    """

    name = None
    #: File keys a scenario file may leave out (their fields' defaults apply); the reader
    #: requires the others (:meth:`from_dict` itself takes the dataclass defaults).
    optional_keys = ()

    @classmethod
    def file_keys(cls):
        """``{file key: (field name, kind)}`` of the model's ``[obstacle.uncertainty]`` table,
        ``kind`` one of ``"length"``, ``"angle"`` (degrees in the file), ``"time"``; a field
        whose default is a tuple takes an array."""
        return {f.metadata.get("key", f.name): (f.name, f.metadata.get("kind", "time"))
                for f in dataclasses.fields(cls)}

    @classmethod
    def array_keys(cls):
        """The file keys that take arrays (a tabulated model's columns)."""
        return tuple(f.metadata.get("key", f.name) for f in dataclasses.fields(cls)
                     if isinstance(f.default, tuple))

    def bounds(self, t):
        """``(h, k, theta_bound)`` at times ``t`` [s]: three float arrays shaped like ``t``
        ([length], [length], [rad])."""
        raise NotImplementedError

    def rates(self):
        """Upper bounds ``(h_rate, k_rate, theta_bound_rate)`` on ``|dh/dt|``, ``|dk/dt|``
        [length/s] and ``|dTheta/dt|`` [rad/s] over all time (the bounds are Lipschitz with
        these constants)."""
        raise NotImplementedError

    def breakpoints(self):
        """Times [s] where the bounds' slopes may change (they are linear in between)."""
        return ()

    def max_bounds(self, t0, t1):
        """The largest ``(h, k, theta_bound)`` over ``[t0, t1]`` [s], each on its own: the
        bounds are piecewise linear, so the maxima are at the ends or at
        :meth:`breakpoints`."""
        t0, t1 = float(t0), float(t1)
        if not t0 <= t1:
            raise ValueError(f"max_bounds: need t0 <= t1 (got {t0!r}, {t1!r})")
        ts = np.array([t0, t1] + [b for b in self.breakpoints() if t0 < b < t1])
        return tuple(float(np.max(v)) for v in self.bounds(ts))

    @property
    def constant(self):
        """True when the bounds never change (every rate 0)."""
        return not any(self.rates())

    def scaled(self, length=1.0, angle=1.0):
        """The same model with every length bound (and its rate and cap) times ``length``
        and every angle bound times ``angle``."""
        length, angle = nonneg_number("length", length), nonneg_number("angle", angle)
        changes = {}
        for f in dataclasses.fields(self):
            kind = f.metadata.get("kind")
            value = getattr(self, f.name)
            if kind in ("length", "angle") and value is not None:
                factor = length if kind == "length" else angle
                changes[f.name] = (tuple(v * factor for v in value) if isinstance(value, tuple)
                                   else value * factor)
        return dataclasses.replace(self, **changes)

    def to_dict(self):
        """The scenario file's ``[obstacle.uncertainty]`` table for this model: ``model``
        first, angles in degrees, optional fields left out when unset."""
        out = {"model": self.name}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            key = f.metadata.get("key", f.name)
            deg = f.metadata.get("kind") == "angle"
            conv = exact_degrees if deg else float
            out[key] = [conv(v) for v in value] if isinstance(value, tuple) else conv(value)
        return out

    @classmethod
    def from_dict(cls, table):
        """The model from its file table (without ``model``; :func:`uncertainty_from_dict`)."""
        keys = {f.metadata.get("key", f.name): f for f in dataclasses.fields(cls)}
        unknown = sorted(set(table) - set(keys))
        if unknown:
            raise ValueError(f"uncertainty model {cls.name!r}: unknown key(s) "
                             f"{', '.join(map(repr, unknown))} (expected some of "
                             f"{', '.join(keys)})")
        kwargs = {}
        for key, f in keys.items():
            if key not in table:
                continue
            value = table[key]
            if f.metadata.get("kind") == "angle":
                arr = real_array(key, value)
                value = (tuple(np.deg2rad(arr).tolist()) if arr.ndim else float(np.deg2rad(arr)))
            kwargs[f.name] = value
        return cls(**kwargs)


def _length():
    """A length bound or rate field (scaled by ``scaled(length=...)``)."""
    return dataclasses.field(default=0.0, metadata={"kind": "length"})


def _angle(key):
    """An angle bound or rate field [rad], stored in the file under ``key`` in degrees."""
    return dataclasses.field(default=0.0, metadata={"kind": "angle", "key": key})


@dataclasses.dataclass(frozen=True)
class Bounded(Uncertainty):
    """The paper's constant bounds (§3): ``|x_U| <= h``, ``|y_U| <= k`` [length],
    ``|theta_U| <= theta_bound`` [rad] at every time."""

    name = "bounded"
    h: float = _length()
    k: float = _length()
    theta_bound: float = _angle("theta_bound_deg")

    def __post_init__(self):
        for f in ("h", "k", "theta_bound"):
            object.__setattr__(self, f, bound_number(f, getattr(self, f)))

    def bounds(self, t):
        t = real_array("t", t)
        return (np.full(t.shape, self.h), np.full(t.shape, self.k),
                np.full(t.shape, self.theta_bound))

    def rates(self):
        return 0.0, 0.0, 0.0


@dataclasses.dataclass(frozen=True)
class Growing(Uncertainty):
    """Bounds that grow linearly after ``t_ref`` [s]: ``h(t) = min(h + h_rate max(0, t -
    t_ref), h_max)``, likewise ``k`` and ``theta_bound`` (each cap optional; a prediction's
    uncertainty that grows with the look-ahead)."""

    name = "growing"
    optional_keys = ("h_rate", "k_rate", "theta_bound_rate_deg", "t_ref", "h_max", "k_max",
                     "theta_bound_max_deg")
    h: float = _length()
    k: float = _length()
    theta_bound: float = _angle("theta_bound_deg")
    h_rate: float = _length()
    k_rate: float = _length()
    theta_bound_rate: float = _angle("theta_bound_rate_deg")
    t_ref: float = 0.0
    h_max: float | None = dataclasses.field(default=None, metadata={"kind": "length"})
    k_max: float | None = dataclasses.field(default=None, metadata={"kind": "length"})
    theta_bound_max: float | None = dataclasses.field(
        default=None, metadata={"kind": "angle", "key": "theta_bound_max_deg"})

    def __post_init__(self):
        for f in ("h", "k", "theta_bound", "h_rate", "k_rate", "theta_bound_rate"):
            object.__setattr__(self, f, bound_number(f, getattr(self, f)))
        t_ref = real_array("t_ref", self.t_ref)
        if t_ref.ndim or not np.isfinite(t_ref):
            raise ValueError(f"t_ref must be one finite time [s] (got {self.t_ref!r})")
        object.__setattr__(self, "t_ref", float(t_ref))
        for f, floor in (("h_max", self.h), ("k_max", self.k),
                         ("theta_bound_max", self.theta_bound)):
            object.__setattr__(self, f, _cap(f, getattr(self, f), floor))

    def breakpoints(self):
        out = [self.t_ref]
        for value, rate, cap in ((self.h, self.h_rate, self.h_max),
                                 (self.k, self.k_rate, self.k_max),
                                 (self.theta_bound, self.theta_bound_rate, self.theta_bound_max)):
            if cap is not None and rate > 0:
                out.append(self.t_ref + (cap - value) / rate)
        return tuple(out)

    def _one(self, t, value, rate, cap):
        out = value + rate * np.maximum(0.0, t - self.t_ref)
        return out if cap is None else np.minimum(out, cap)

    def bounds(self, t):
        t = real_array("t", t)
        return (self._one(t, self.h, self.h_rate, self.h_max),
                self._one(t, self.k, self.k_rate, self.k_max),
                self._one(t, self.theta_bound, self.theta_bound_rate, self.theta_bound_max))

    def rates(self):
        # a capped bound stops growing at its cap; a cap equal to the start never grows
        def rate(value, r, cap):
            return 0.0 if cap is not None and cap <= value else r
        return (rate(self.h, self.h_rate, self.h_max), rate(self.k, self.k_rate, self.k_max),
                rate(self.theta_bound, self.theta_bound_rate, self.theta_bound_max))


@dataclasses.dataclass(frozen=True)
class Tabulated(Uncertainty):
    """Bounds sampled at increasing times ``t`` [s], interpolated linearly in between and
    held at the first and last samples outside (``numpy.interp``)."""

    name = "table"
    t: tuple = ()
    h: tuple = dataclasses.field(default=(), metadata={"kind": "length"})
    k: tuple = dataclasses.field(default=(), metadata={"kind": "length"})
    theta_bound: tuple = dataclasses.field(default=(), metadata={"kind": "angle",
                                                                 "key": "theta_bound_deg"})

    def __post_init__(self):
        t = real_array("t", self.t)
        if t.ndim != 1 or t.size == 0:
            raise ValueError(f"t must be a non-empty 1-d array of times [s] (got {self.t!r})")
        if not np.isfinite(t).all():
            raise ValueError("t must be finite")
        if np.any(np.diff(t) <= 0):
            i = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise ValueError(f"t must increase strictly (t[{i}] = {t[i]:g}, "
                             f"t[{i + 1}] = {t[i + 1]:g})")
        object.__setattr__(self, "t", tuple(t.tolist()))
        for f in ("h", "k", "theta_bound"):
            arr = nonneg(f, getattr(self, f))
            if arr.shape != t.shape:
                raise ValueError(f"{f} must have one value per time ({t.size}; got shape "
                                 f"{arr.shape})")
            if (arr > MAX_MAGNITUDE).any():
                raise ValueError(f"{f} must be at most {MAX_MAGNITUDE:g}")
            object.__setattr__(self, f, tuple(arr.tolist()))

    def bounds(self, t):
        t = real_array("t", t)
        ts = np.asarray(self.t)
        return tuple(np.interp(t, ts, np.asarray(getattr(self, f)))
                     for f in ("h", "k", "theta_bound"))

    def breakpoints(self):
        return self.t

    def rates(self):
        ts = np.asarray(self.t)
        if ts.size < 2:
            return 0.0, 0.0, 0.0
        dt = np.diff(ts)
        return tuple(float(np.max(np.abs(np.diff(np.asarray(getattr(self, f)))) / dt))
                     for f in ("h", "k", "theta_bound"))


def register_uncertainty_model(cls):
    """Register an :class:`Uncertainty` subclass under its ``name`` and return it.

    The name must be a non-empty string that is not taken (the package's registries all
    refuse a duplicate rather than replace it silently).
    """
    if not (isinstance(cls, type) and issubclass(cls, Uncertainty)):
        raise TypeError(f"an uncertainty model must be an Uncertainty subclass (got {cls!r})")
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"uncertainty model {cls.__name__} must be a dataclass")
    return register(UNCERTAINTY_MODELS, cls.name, cls, "uncertainty model")


for _cls in (Bounded, Growing, Tabulated):
    register_uncertainty_model(_cls)


def get_uncertainty_model(name):
    """The registered model class for ``name``."""
    if isinstance(name, str) and name in UNCERTAINTY_MODELS:
        return UNCERTAINTY_MODELS[name]
    raise ValueError(f"uncertainty model must be one of {tuple(UNCERTAINTY_MODELS)} "
                     f"(got {name!r})")


def uncertainty_from_dict(table):
    """The model of a scenario file's ``[obstacle.uncertainty]`` (or ``[uncertainty]``) table;
    without ``model`` it is ``"bounded"``, so today's keys load unchanged."""
    if not isinstance(table, dict):
        raise TypeError(f"an uncertainty table must be a dict (got {type(table).__name__})")
    table = dict(table)
    cls = get_uncertainty_model(table.pop("model", "bounded"))
    return cls.from_dict(table)

