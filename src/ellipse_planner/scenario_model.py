"""The scenario's domain model: moving uncertain ellipses and the planning problem (paper §3).

:class:`Sinusoid` and :class:`Table` trajectories, :class:`Obstacle` (semi-axes, a nominal
trajectory and an :mod:`uncertainty <ellipse_planner.uncertainty>` model), :class:`Scenario`
(obstacles, domain, start, goal, horizon), the paper's example (:func:`paper_scenario`),
:func:`with_uncertainty` and :func:`check_scenario`.  Reading and writing scenario files is
:mod:`ellipse_planner.scenario`, which gathers this module's names too and documents the
file schema.  This module imports only leaf modules (checks, geometry, uncertainty), so
nothing imports back into it.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace

import numpy as np

from .checks import MAX_MAGNITUDE, bound_number, nonneg
from .checks import show as _show
from .geometry import box_half_widths, uncertain_box
from .uncertainty import Bounded, Uncertainty

__all__ = [
    "MAX_MAGNITUDE",
    "MAX_OBSTACLES",
    "Obstacle",
    "Scenario",
    "Sinusoid",
    "Table",
    "check_scenario",
    "paper_scenario",
    "with_uncertainty",
]


#: The most obstacles a scenario may hold: a plan over 1000 takes about 0.45 GB and
#: 40-50 s on this project's 2-core machine, and the objective's tables grow with the count.
MAX_OBSTACLES = 1000


def number_problem(value, limit=MAX_MAGNITUDE):
    """``(float, None)`` for a finite real number of magnitude at most ``limit``, else
    ``(None, problem)`` with the problem as ``'must ...'`` text: the one rule the file
    reader (:mod:`ellipse_planner.scenario`) and the constructors here both apply."""
    if isinstance(value, bool | np.bool_):
        return None, f"must be a number, not a boolean (got {_show(value)})"
    if not isinstance(value, numbers.Real):
        return None, f"must be a number (got {_show(value)})"
    try:
        out = float(value)
    except OverflowError:
        out = math.inf
    if not math.isfinite(out):
        return None, f"must be finite (got {_show(value)})"
    if abs(out) > limit:
        return None, f"must be at most {limit:g} in magnitude (got {_show(value)})"
    return out, None


def _number(name, value, limit=MAX_MAGNITUDE):
    """:func:`number_problem` as a ValueError ``NAME: problem``, for the constructors."""
    out, problem = number_problem(value, limit)
    if problem:
        raise ValueError(f"{name}: {problem}")
    return out


def _float_vector(name, values):
    """A 1-d float array of finite numbers, for the programmatic constructors."""
    arr = np.array(values, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-d sequence of numbers")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return arr


def samples_problem(t):
    """Why ``t`` cannot be sample times (as ``'must ...'`` text), or ``None``."""
    if t.size < 2:
        return f"needs at least 2 samples (got {t.size})"
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0])
        return (f"must be strictly increasing (t[{i + 1}] = {float(t[i + 1])!r} "
                f"after t[{i}] = {float(t[i])!r})")
    return None


@dataclass(frozen=True)
class Sinusoid:
    """``c0 + sum_i A_i sin(omega_i t + phi_i)``, vectorized over ``t`` [s]."""

    c0: float
    terms: tuple[tuple[float, float, float], ...] = ()  # (A, omega [rad/s], phi [rad])

    def __post_init__(self):
        # finite numbers: a NaN centre made every clearance NaN and the certificate ground on
        # to its work limit (issue 21).  (Files also cap them at MAX_MAGNITUDE; in Python a
        # rate such as 1e12 rad/s stays possible, for the certificate's work-limit tests.)
        object.__setattr__(self, "c0", _number("Sinusoid.c0", self.c0, np.inf))
        try:
            terms = [tuple(term) for term in self.terms]
        except TypeError:
            raise ValueError(f"Sinusoid.terms: must be a sequence of (A, omega, phi) "
                             f"triples (got {_show(self.terms)})") from None
        out = []
        for i, term in enumerate(terms):
            if len(term) != 3:
                raise ValueError(f"Sinusoid.terms[{i}]: must be (A, omega, phi), three "
                                 f"numbers (got {_show(term)})")
            out.append(tuple(_number(f"Sinusoid.terms[{i}][{j}]", v, np.inf)
                             for j, v in enumerate(term)))
        object.__setattr__(self, "terms", tuple(out))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, float(self.c0))
        for amp, omega, phi in self.terms:
            out += amp * np.sin(omega * t + phi)
        return out

    def speed_bound(self):
        """Upper bound on ``|d/dt|`` over all t: ``sum |A_i omega_i|``."""
        return float(sum(abs(amp * omega) for amp, omega, _ in self.terms))


@dataclass(frozen=True)
class Table:
    """A recorded trajectory: samples ``(t_i, v_i)`` interpolated linearly, vectorized over t.

    Outside ``[t_0, t_last]`` the trajectory holds its end values (``np.interp``'s
    behaviour): the obstacle rests at its first sample before ``t_0`` and at its last sample
    after ``t_last``.

    Parameters
    ----------
    t : sequence of float
        Sample times [s], finite and strictly increasing, at least two.
    values : sequence of float
        Finite values at those times ([length] or [rad]), as many as ``t``.

    Both are stored as tuples of floats, so tables compare equal and hash by value.
    """

    t: tuple[float, ...]
    values: tuple[float, ...]
    _t: np.ndarray = field(init=False, repr=False, compare=False)
    _v: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        t = _float_vector("Table.t", self.t)
        v = _float_vector("Table.values", self.values)
        problem = samples_problem(t)
        if problem:
            raise ValueError(f"Table.t {problem}")
        if v.size != t.size:
            raise ValueError(f"Table.values must have as many entries as Table.t ({t.size}), "
                             f"got {v.size}")
        t.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "t", tuple(t.tolist()))
        object.__setattr__(self, "values", tuple(v.tolist()))
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_v", v)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return np.asarray(np.interp(t, self._t, self._v), dtype=float).reshape(t.shape)

    def speed_bound(self):
        """Upper bound on ``|d/dt|`` over all t: the largest ``|slope|`` of a segment.

        This is the Lipschitz constant of the interpolant: inside a segment the derivative
        is that segment's slope, at a sample both one-sided derivatives are slopes of
        adjacent segments, and outside the sample range the trajectory is at rest.  (It is
        computed in floating point, so it is exact up to a few units in the last place.)
        """
        return float(np.max(np.abs(np.diff(self._v)) / np.diff(self._t)))


@dataclass(frozen=True, init=False)
class Obstacle:
    """An elliptical obstacle moving along a nominal trajectory with bounded uncertainty.

    ``Obstacle(name, a, b, x, y, theta, h=0, k=0, theta_bound=0)`` is the paper's obstacle
    (§3): constant bounds, a :class:`~ellipse_planner.uncertainty.Bounded` model.  Give
    ``uncertainty=`` instead for bounds that change with time (any
    :class:`~ellipse_planner.uncertainty.Uncertainty`, e.g. ``Growing``); scalars given with a
    ``Bounded`` model replace its fields (so ``dataclasses.replace(o, h=...)`` works).

    Attributes
    ----------
    name : str
    a, b : float
        Semi-axes [length], ``a`` along the ellipse's own x-axis.
    x, y, theta : Sinusoid or Table
        Nominal centre [length] and rotation [rad] as functions of time [s].
    uncertainty : Uncertainty
        The bounds on the centre offset (world x, y) [length] and the rotation offset [rad]
        at every time: :meth:`bounds` reads it.
    h, k, theta_bound : float
        (Properties.)  The constant bounds of a model whose bounds never change; reading them
        on a model that changes with time raises ValueError, so that no consumer silently
        takes one number for a bound that grows.
    """

    name: str
    a: float
    b: float
    x: Sinusoid | Table
    y: Sinusoid | Table
    theta: Sinusoid | Table
    uncertainty: Uncertainty

    def __init__(self, name, a, b, x, y, theta, h=None, k=None, theta_bound=None,
                 uncertainty=None):
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"Obstacle.name: must be a non-empty string (got {_show(name)})")
        for attr, traj in (("x", x), ("y", y), ("theta", theta)):
            if not (callable(traj) and hasattr(traj, "speed_bound")):
                raise TypeError(f"{name}.{attr} must be a trajectory, a Sinusoid or a Table "
                                f"(got {type(traj).__name__})")
        scalars = {f: v for f, v in (("h", h), ("k", k), ("theta_bound", theta_bound))
                   if v is not None}
        for attr, value in scalars.items():
            _bounded(f"{name}.{attr}", value)
        if uncertainty is None:
            uncertainty = Bounded(**scalars)
        elif not isinstance(uncertainty, Uncertainty):
            raise TypeError(f"{name}.uncertainty must be an Uncertainty model (got "
                            f"{type(uncertainty).__name__})")
        elif scalars:
            if not isinstance(uncertainty, Bounded):
                raise ValueError(f"{name}: its uncertainty is a {uncertainty.name!r} model; "
                                 f"change its bounds through the model, not with "
                                 f"{', '.join(scalars)}")
            uncertainty = replace(uncertainty, **scalars)
        for attr, value in (("name", name), ("a", a), ("b", b), ("x", x), ("y", y),
                            ("theta", theta), ("uncertainty", uncertainty)):
            object.__setattr__(self, attr, value)
        for attr in ("a", "b"):
            _bounded(f"{name}.{attr}", getattr(self, attr))
        # The constant bounds, once (the certificate reads them every round): not a field.
        held = (tuple(float(v) for v in uncertainty.bounds(0.0)) if uncertainty.constant
                else None)
        object.__setattr__(self, "_held", held)

    @property
    def constant_bounds(self):
        """``(h, k, theta_bound)`` when the uncertainty never changes, else ``None``."""
        return self._held

    def _constant(self, attr):
        if self._held is None:
            raise ValueError(f"obstacle {self.name!r}: its {self.uncertainty.name!r} "
                             f"uncertainty changes with time, so it has no single {attr}; "
                             f"use obstacle.bounds(t)")
        return self._held[("h", "k", "theta_bound").index(attr)]

    @property
    def h(self):
        """Constant bound on the centre offset along world x [length] (class docstring)."""
        return self._constant("h")

    @property
    def k(self):
        """Constant bound on the centre offset along world y [length] (class docstring)."""
        return self._constant("k")

    @property
    def theta_bound(self):
        """Constant bound on the rotation offset [rad] (class docstring)."""
        return self._constant("theta_bound")

    def nominal(self, t):
        """Nominal centre and rotation at times ``t``: three arrays shaped like ``t``."""
        return self.x(t), self.y(t), self.theta(t)

    def bounds(self, t):
        """``(h, k, theta_bound)`` at times ``t`` [s]: three arrays shaped like ``t``."""
        return self.uncertainty.bounds(t)

    def box(self, t):
        """The paper's bounding box at times ``t`` (§3.1): ``(xc, yc, theta, a_rb, b_rb)``,
        with the uncertainty bounds at those times."""
        xc, yc, th = self.nominal(t)
        h, k, tb = self._held or self.bounds(np.asarray(t, dtype=float))
        tf, h, k, tb = (np.asarray(v, dtype=float) for v in (th, h, k, tb))
        if _box_arguments_hold(tf, h, k, tb):
            # a and b were checked when the obstacle was made: the same arithmetic, unchecked
            a_rb, b_rb = box_half_widths(np.float64(self.a), np.float64(self.b), tf, h, k, tb)
        else:  # the checked form, for its message
            a_rb, b_rb = uncertain_box(self.a, self.b, th, h, k, tb)
        return xc, yc, th, np.asarray(a_rb), np.asarray(b_rb)


def _box_arguments_hold(theta, h, k, theta_bound):
    """Whether :func:`~ellipse_planner.geometry.uncertain_box`'s checks would pass on these
    (float arrays; an obstacle's semi-axes were checked when it was made): the rotation
    finite, the bounds >= 0 and finite.  Then :func:`~ellipse_planner.geometry.
    box_half_widths` gives the same bits without them."""
    return bool(np.isfinite(theta).all()
                and all(np.all((v >= 0) & (v < np.inf)) for v in (h, k, theta_bound)))


def boxes(obstacles, t):
    """Every obstacle's :meth:`Obstacle.box` at times ``t`` [s] ``(T,)``, stacked: five
    ``(O, T)`` arrays ``xc, yc, theta, a_rb, b_rb``, the same bits as the obstacles one by one.

    A crowd's safe sets need this at every time grid of a plan (the objective's samples, each
    lattice's layers, the certificate's rounds), and one obstacle's box is some forty numpy
    calls on a short array.  The obstacles whose centre and rotation are :class:`Sinusoid`
    and whose bounds are constant are evaluated together, a group of the same term counts at
    a time, with every element computed by the same operations in the same order as
    :meth:`Obstacle.box` does; the others one by one.
    """
    obstacles = tuple(obstacles)
    t = np.asarray(t, dtype=float)
    out = tuple(np.empty((len(obstacles), t.size)) for _ in range(5))
    groups = {}
    for i, o in enumerate(obstacles):
        models = (o.x, o.y, o.theta) if type(o) is Obstacle else ()
        if o._held is not None and models and all(type(m) is Sinusoid for m in models):
            groups.setdefault(tuple(len(m.terms) for m in models), []).append(i)
        else:
            for arr, row in zip(out, o.box(t), strict=True):
                arr[i] = row
    for index in groups.values():
        group = [obstacles[i] for i in index]
        xc, yc, th = (_sinusoids([getattr(o, attr) for o in group], t)
                      for attr in ("x", "y", "theta"))
        h, k, tb = (np.array([o._held[j] for o in group])[:, None] for j in range(3))
        if not _box_arguments_hold(th, h, k, tb):
            for i in index:  # the checked form, one by one, for its message
                for arr, row in zip(out, obstacles[i].box(t), strict=True):
                    arr[i] = row
            continue
        a = np.array([np.float64(o.a) for o in group])[:, None]
        b = np.array([np.float64(o.b) for o in group])[:, None]
        a_rb, b_rb = box_half_widths(a, b, th, h, k, tb)
        for arr, rows in zip(out, (xc, yc, th, a_rb, b_rb), strict=True):
            arr[index] = rows
    return out


def _sinusoids(models, t):
    """:class:`Sinusoid` ``models`` of the same term count at ``t``, stacked ``(M, T)``: each
    row the bits of ``model(t)``."""
    out = np.empty((len(models), t.size))
    out[:] = np.array([float(m.c0) for m in models])[:, None]
    for j in range(len(models[0].terms)):
        amp, omega, phi = (np.array([m.terms[j][q] for m in models])[:, None]
                           for q in range(3))
        out += amp * np.sin(omega * t + phi)
    return out


@dataclass(frozen=True)
class Scenario:
    """Obstacles plus the planning problem's domain, start, goal and horizon.

    ``meta`` (not compared) records where the scenario came from (``meta["source"]``: a file
    path, ``"<dict>"`` or ``"paper"``) and, from a file, its optional ``name`` and
    ``description``.
    """

    obstacles: tuple[Obstacle, ...]
    domain: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)  # xmin, xmax, ymin, ymax
    start: tuple[float, float] = (0.0, 0.0)
    goal: tuple[float, float] = (1.0, 1.0)
    horizon: float = 10.0  # t_expt [s]
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        """The file reader's checks (:mod:`ellipse_planner.scenario`), for a scenario built
        in Python: ``Scenario: KEY: problem`` in one line."""
        def fail(key, problem):
            raise ValueError(f"Scenario: {key}: {problem}")

        try:
            obstacles = tuple(self.obstacles)
        except TypeError:
            fail("obstacles", f"must be a sequence of Obstacle (got {_show(self.obstacles)})")
        if len(obstacles) > MAX_OBSTACLES:
            fail("obstacles", f"at most {MAX_OBSTACLES} obstacles (got {len(obstacles)}; "
                              f"scenario.MAX_OBSTACLES)")
        names = {}
        for i, o in enumerate(obstacles):
            if not isinstance(o, Obstacle):
                fail(f"obstacles[{i}]", f"must be an Obstacle (got {type(o).__name__})")
            if o.name in names:
                fail(f"obstacles[{i}].name", f"duplicate name {o.name!r} (first used by "
                                             f"obstacles[{names[o.name]}])")
            names[o.name] = i
        try:
            domain = tuple(self.domain)
        except TypeError:
            domain = ()
        if len(domain) != 4:
            fail("domain", f"must be (xmin, xmax, ymin, ymax) (got {_show(self.domain)})")
        domain = tuple(_number(f"Scenario: domain.{n}", v)
                       for n, v in zip(("xmin", "xmax", "ymin", "ymax"), domain, strict=True))
        for axis, lo, hi in (("x", *domain[:2]), ("y", *domain[2:])):
            if not lo < hi:
                fail(f"domain.{axis}max", f"must be > domain.{axis}min (got {axis}min = "
                                          f"{lo!r}, {axis}max = {hi!r})")
        points = {}
        for key in ("start", "goal"):
            value = getattr(self, key)
            try:
                pair = tuple(value)
            except TypeError:
                pair = ()
            if len(pair) != 2:
                fail(key, f"must be (x, y), two numbers (got {_show(value)})")
            x, y = (_number(f"Scenario: {key}[{i}]", v) for i, v in enumerate(pair))
            if not (domain[0] <= x <= domain[1] and domain[2] <= y <= domain[3]):
                fail(key, f"({x!r}, {y!r}) is outside the domain [{domain[0]!r}, "
                          f"{domain[1]!r}] x [{domain[2]!r}, {domain[3]!r}]")
            points[key] = (x, y)
        horizon = _number("Scenario: horizon", self.horizon)
        if horizon <= 0:
            fail("horizon", f"must be > 0 (got {_show(self.horizon)})")
        for attr, value in (("obstacles", obstacles), ("domain", domain),
                            ("start", points["start"]), ("goal", points["goal"]),
                            ("horizon", horizon)):
            object.__setattr__(self, attr, value)


_PAPER_THETA_BOUND = float(np.deg2rad(10.0))  # this workbook's default Theta [rad]


def _sin(c0, *terms):
    return Sinusoid(float(c0), tuple((float(a), float(w), float(p)) for a, w, p in terms))


def _bounded(name, value):
    """``value`` as a float array, refusing NaN, negative, infinite and absurd entries
    (above :data:`MAX_MAGNITUDE`) with a ValueError naming ``name``."""
    arr = nonneg(name, value)
    if (arr > MAX_MAGNITUDE).any():
        raise ValueError(f"{name} must be at most {MAX_MAGNITUDE:g} (got {value!r})")
    return arr


def paper_scenario(h=0.02, k=0.02, theta_bound=_PAPER_THETA_BOUND):
    """The paper's five moving ellipses E1..E5 exactly as its §4.1 footnote gives them.

    The paper does not state the uncertainty it used for its example; the defaults
    ``h = k = 0.02`` and ``theta_bound = 10 deg`` are this workbook's choice.  The same
    ``(h, k, theta_bound)`` applies to all five obstacles.

    Parameters
    ----------
    h, k : float
        Centre uncertainty along world x and y [length], >= 0.
    theta_bound : float
        Rotation uncertainty [rad], >= 0.

    Raises
    ------
    ValueError
        If ``h``, ``k`` or ``theta_bound`` is negative, NaN, infinite or above
        :data:`MAX_MAGNITUDE` (the message names it).
    """
    unc = {name: bound_number(name, value)
           for name, value in (("h", h), ("k", k), ("theta_bound", theta_bound))}
    obstacles = (
        Obstacle("E1", 0.12, 0.06, _sin(0.55, (1 / 20, 1, 0)), _sin(0.45, (1 / 20, 1, 0)),
                 _sin(0.0, (1.5, 1.5, 0)), **unc),
        Obstacle("E2", 0.04, 0.12, _sin(0.20, (1 / 20, 2, 0)), _sin(0.15, (1 / 20, 1, 0)),
                 _sin(0.0, (1.5, 2.0, 0)), **unc),
        Obstacle("E3", 0.04, 0.12, _sin(0.80, (1 / 20, 1, 0)), _sin(0.80, (1 / 20, 1, 0)),
                 _sin(np.pi / 4, (1.5, 2.5, 0)), **unc),
        Obstacle("E4", 0.12, 0.04, _sin(0.20, (1 / 20, 2, 0)), _sin(0.80, (1 / 20, 1, 0)),
                 _sin(np.pi / 2, (1.5, 1.25, 0)), **unc),
        Obstacle("E5", 0.12, 0.04, _sin(0.80, (1 / 20, 2, 0)), _sin(0.20, (1 / 20, 1, 0)),
                 _sin(np.pi / 3, (1.0, 3.0, 0)), **unc),
    )
    return Scenario(obstacles=obstacles, meta={"source": "paper"})


def with_uncertainty(scenario, *, h=None, k=None, theta_bound=None):
    """The scenario with every obstacle's ``h``, ``k`` [length] and/or ``theta_bound`` [rad]
    replaced by the given values (``None`` keeps each obstacle's own); the replaced values are
    listed in ``meta["overrides"]``.  Raises ``ValueError`` naming a negative, NaN, infinite or
    absurd (above :data:`MAX_MAGNITUDE`) value.

    Constant bounds (the CLI's ``--h``, ``--k``, ``--theta-bound-deg``): an obstacle with a
    :class:`~ellipse_planner.uncertainty.Bounded` model has the given fields replaced; one
    with a model that changes with time gets a ``Bounded`` model when all three are given,
    and a ValueError naming it otherwise (half a growing model and half a constant one is
    neither)."""
    overrides = {name: bound_number(name, value)
                 for name, value in (("h", h), ("k", k), ("theta_bound", theta_bound))
                 if value is not None}
    if not overrides:
        return scenario
    obstacles = []
    for o in scenario.obstacles:
        if isinstance(o.uncertainty, Bounded):
            obstacles.append(replace(o, uncertainty=replace(o.uncertainty, **overrides)))
        elif len(overrides) == 3:
            obstacles.append(replace(o, uncertainty=Bounded(**overrides)))
        else:
            missing = [n for n in ("h", "k", "theta_bound") if n not in overrides]
            raise ValueError(f"obstacle {o.name!r} has a {o.uncertainty.name!r} uncertainty "
                             f"model: to replace it by constant bounds give "
                             f"{', '.join(missing)} too")
    return replace(scenario, obstacles=tuple(obstacles),
                   meta={**scenario.meta, "overrides": overrides})


def check_scenario(scenario):
    """``scenario`` itself if it is a :class:`Scenario`, else a TypeError saying how to get
    one."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario (got {type(scenario).__name__}); "
                        f"use paper_scenario(), load_scenario(FILE) or get_scenario(NAME)")
    return scenario
