"""Path families behind one interface; the paper's B-spline is one (paper §2 and §4).

A *path family* maps a vector of free parameters ``x`` to a robot trajectory from the
scenario's start (at ``t = 0``) to its goal.  Everything the planner, the objective,
:func:`~ellipse_planner.certify.certify`, the robustness study and the figures need from a
family is :class:`PathFamily`:

=====================  ======================================================================
``n_free``             number of free parameters
``start``, ``goal``    positions [length]
``bounds(domain)``     ``(lo, hi)`` per free parameter, for the optimiser
``t_goal``             the latest arrival time [s] of any member; the objective samples
                       ``[0, t_goal]`` (for a fixed-arrival family it *is* the arrival)
``arrival_time(x)``    each path's arrival time [s], ``(P,)``; after it the robot waits at
                       the goal
``positions(x, t)``    positions ``(P, T, 2)`` [length] at times ``t`` [s]
``speed_bound(x)``     an upper bound on the speed over the whole interval [length/s]
``length(x)``          the path length [length]
=====================  ======================================================================

A family that is linear in a fixed time basis (every spline is) also offers
``linear_basis(t)`` and ``coefficients(x)``, which the objective uses to evaluate a whole
population with one matrix product; any other family gets the generic ``positions``.

Every caller takes ``path=`` and, when it is ``None``, uses :func:`paper_path` for the
scenario: nothing else builds a family.  :func:`resolve_path` does that and checks the
scenario's horizon: a path must arrive by ``scenario.horizon`` (an arrival later than the
horizon is an error naming both), and certification and the robustness study cover
``[0, horizon]``, the wait at the goal included.  :data:`PATH_FAMILIES` lists the families
the command line offers.
"""

from __future__ import annotations

import abc

import numpy as np
from scipy.interpolate import BSpline

from .checks import positive, real_array

__all__ = [
    "MAX_STEPS",
    "PATH_FAMILIES",
    "PathFamily",
    "SplinePath",
    "check_horizon",
    "domain_bounds",
    "get_path",
    "paper_path",
    "register_path_family",
    "resolve_path",
    "time_grid",
]


MAX_STEPS = 10**6  # most steps of a sample grid: dt >= 1e-5 s on the paper's 10 s horizon


def time_grid(t_end, dt):
    """Sample times ``0, dt, 2 dt, ..., t_end`` [s], the last one exactly ``t_end``.

    The paper does not give its grid; ours is ``dt = 0.01 s`` (701 samples on the paper's
    ``[0, 7]`` s).  At most :data:`MAX_STEPS` steps: a finer grid is refused, naming ``dt``
    and the smallest step allowed, since every array on it (and the Monte Carlo's work per
    run) grows with it.
    """
    dt = positive("dt", dt)
    t_end = float(t_end)
    if not (np.isfinite(t_end) and t_end >= 0):
        raise ValueError(f"t_end must be a finite time >= 0 [s] (got {t_end!r})")
    n = int(np.ceil(t_end / dt - 1e-9))
    if n > MAX_STEPS:
        raise ValueError(f"dt = {dt:g} s gives {n:.3g} steps on [0, {t_end:g}] s, more than "
                         f"MAX_STEPS = {MAX_STEPS:.0e}: use dt >= {t_end / MAX_STEPS:.3g} s")
    t = np.minimum(np.arange(n + 1) * dt, t_end)
    t[-1] = t_end
    return t


def domain_bounds(domain, start, per_axis):
    """Bounds ``[lo, hi)`` keeping ``per_axis`` offsets from ``start`` inside the domain.

    Layout ``[x offsets..., y offsets...]``; the upper ends are open (``nextafter``), as
    the paper's ``[0, 1)``.
    """
    xmin, xmax, ymin, ymax = domain
    sx, sy = start
    lo = np.r_[np.full(per_axis, xmin - sx), np.full(per_axis, ymin - sy)]
    hi = np.r_[np.full(per_axis, xmax - sx), np.full(per_axis, ymax - sy)]
    return list(zip(lo, np.nextafter(hi, -np.inf), strict=True))


class PathFamily(abc.ABC):
    """Interface of a path family (module docstring).

    Subclasses set ``start``, ``goal``, ``n_free`` and ``t_goal`` and implement the
    abstract methods; :meth:`check_x` and :meth:`arrival_time` come for free.
    """

    start: np.ndarray
    goal: np.ndarray
    n_free: int
    t_goal: float

    @abc.abstractmethod
    def bounds(self, domain):
        """``(lo, hi)`` per free parameter for the scenario's ``domain``."""

    @abc.abstractmethod
    def positions(self, x, t):
        """Positions ``(P, T, 2)`` [length] of the paths ``x`` ``(P, n_free)`` at ``t`` [s]."""

    @abc.abstractmethod
    def speed_bound(self, x):
        """Upper bound on each path's speed over all time [length/s], ``(P,)``."""

    @abc.abstractmethod
    def length(self, x):
        """Path length [length], ``(P,)``."""

    def arrival_time(self, x):
        """Arrival time [s] of each path, ``(P,)``; fixed families arrive at ``t_goal``."""
        return np.full(self.check_x(x).shape[0], self.t_goal)

    def linear_basis(self, t):
        """``None``, or a basis ``(T, N)`` with positions ``start + coefficients(x) @ basis.T``."""
        return None

    def check_x(self, x):
        """``x`` as a finite float array ``(P, n_free)``; a ValueError naming ``x`` if not."""
        x = real_array("x", x)
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.n_free:
            raise ValueError(f"x must have shape (P, {self.n_free}) or ({self.n_free},) "
                             f"(got {x.shape})")
        if not np.all(np.isfinite(x)):
            raise ValueError("x must be finite")
        return x


class SplinePath(PathFamily):
    """A family of B-spline paths from ``start`` to ``goal`` (paper §2, §4).

    Each axis is ``x(t) = start_x + sum_i c_i B_i(t)`` with the same B-spline basis ``B_i``
    for x and y, so both reach the goal at the same time.  The paper's default: order 2
    (linear), knots 0, 2, ..., 10 [s], so N = 4 coefficients per axis.  Every basis function
    vanishes at the first knot, so the path starts at ``start``.  The last coefficient is
    solved from the goal condition ``x(t_goal) = goal`` (for the paper's basis
    ``c_4 = 2 - c_3`` and ``t_goal = 7 s``), which leaves ``N - 1`` free coefficients per
    axis, ``[X1, X2, X3, Y1, Y2, Y3]`` for the paper, bounded to the domain.  After
    ``t_goal`` the robot waits at the goal.

    Parameters
    ----------
    knots : sequence of float
        Knot vector [s], non-decreasing, ``knots[0]`` is the start time.  Paper: 0, 2, ..., 10.
    order : int
        Polynomial order (degree + 1).  Paper: 2 (linear, C0 paths).
    start, goal : (float, float)
        Start and goal positions [length].  Paper: (0, 0) and (1, 1).
    t_goal : float, optional
        Time [s] at which the goal is reached.  Default: the middle of the first knot span of
        the last basis function, which is 7 s for the paper's basis (where the last two hat
        functions are 1/2 each, so ``c_N = 2 - c_{N-1}``).

    Attributes
    ----------
    n_basis : int
        Basis functions per axis, N.
    n_free : int
        Free parameters per path, ``2 (N - 1)``; layout ``[x coefficients..., y coefficients...]``.
    """

    def __init__(self, knots=(0.0, 2.0, 4.0, 6.0, 8.0, 10.0), order=2, start=(0.0, 0.0),
                 goal=(1.0, 1.0), t_goal=None):
        knots = np.asarray(knots, dtype=float)
        if isinstance(order, bool) or int(order) != order:
            raise ValueError(f"order must be an integer >= 1 (got {order!r})")
        order = int(order)
        if order < 1:
            raise ValueError(f"order must be >= 1 (got {order})")
        if knots.ndim != 1 or not np.all(np.isfinite(knots)) or np.any(np.diff(knots) < 0):
            raise ValueError("knots must be a finite, non-decreasing 1-D sequence")
        self.degree = order - 1
        self.order = order
        self.knots = knots
        self.n_basis = knots.size - order
        if self.n_basis < 2:
            raise ValueError(f"knots and order give {self.n_basis} basis functions; need >= 2")
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        for name, p in (("start", self.start), ("goal", self.goal)):
            if p.shape != (2,) or not np.all(np.isfinite(p)):
                raise ValueError(f"{name} must be a finite (x, y) pair (got {p!r})")
        if t_goal is None:
            lo, hi = knots[-order - 1], knots[-order]
            t_goal = 0.5 * (lo + hi)
        self.t_goal = float(t_goal)
        if not knots[0] < self.t_goal <= knots[-order]:
            raise ValueError(f"t_goal must be in ({knots[0]}, {knots[-order]}] (got {t_goal})")
        at0 = self.basis(np.array([knots[0]]))[0]
        if np.any(np.abs(at0) > 1e-12):
            raise ValueError("every basis function must vanish at the first knot (the start)")
        at_goal = self.basis(np.array([self.t_goal]))[0]
        if at_goal[-1] <= 1e-12:
            raise ValueError("the last basis function must be non-zero at t_goal")
        # c_last = (goal - start - sum_{i<last} c_i B_i(t_goal)) / B_last(t_goal)
        self._goal_weights = -at_goal[:-1] / at_goal[-1]
        self._goal_offset = (self.goal - self.start) / at_goal[-1]
        self.n_free = 2 * (self.n_basis - 1)
        # Piecewise-linear paths: the breakpoints give the exact length.
        if self.degree == 1:
            inner = knots[(knots > 0) & (knots < self.t_goal)]
            self._length_t = np.unique(np.concatenate([[0.0], inner, [self.t_goal]]))
        else:
            self._length_t = np.linspace(0.0, self.t_goal, 2001)
        self._length_basis = self.positions_matrix(self._length_t)  # (L, N)

    @classmethod
    def paper(cls, start=(0.0, 0.0), goal=(1.0, 1.0)):
        """The paper's basis: order 2, knots 0, 2, ..., 10, goal reached at 7 s."""
        return cls(start=start, goal=goal)

    def __repr__(self):
        knots = ", ".join(f"{v:g}" for v in self.knots)
        return (f"SplinePath(order={self.order}, knots=[{knots}], t_goal={self.t_goal:g}, "
                f"start={tuple(self.start.tolist())}, goal={tuple(self.goal.tolist())})")

    def bounds(self, domain):
        """Free coefficients stay in the domain (relative to the start), ``[lo, hi)``."""
        return domain_bounds(domain, self.start, self.n_basis - 1)

    def basis(self, t):
        """Dense basis matrix ``(T, N)`` at times ``t`` [s].

        Each column is ``scipy.interpolate.BSpline.basis_element`` of its knots, so times
        before ``knots[order - 1]`` (outside scipy's base interval for an unclamped knot
        vector, such as the paper's ``[0, 2)``) are evaluated correctly too.
        """
        t = np.asarray(t, dtype=float).ravel()
        out = np.empty((t.size, self.n_basis))
        for i in range(self.n_basis):
            elem = BSpline.basis_element(self.knots[i:i + self.order + 1], extrapolate=False)
            out[:, i] = elem(t)
        return np.nan_to_num(out, nan=0.0)

    def coefficients(self, x):
        """Full coefficients ``(P, 2, N)`` from free parameters ``x`` of shape ``(P, n_free)``."""
        x = self.check_x(x)
        free = x.reshape(x.shape[0], 2, self.n_basis - 1)
        last = free @ self._goal_weights + self._goal_offset  # (P, 2)
        return np.concatenate([free, last[..., None]], axis=2)

    def positions_matrix(self, t):
        """Basis at times ``t`` with the path's hold after ``t_goal``: ``(T, N)``."""
        return self.basis(np.minimum(np.asarray(t, dtype=float), self.t_goal))

    def linear_basis(self, t):
        """The basis with the hold after arrival, ``(T, N)`` (see :class:`PathFamily`)."""
        return self.positions_matrix(t)

    def positions(self, x, t):
        """Positions ``(P, T, 2)`` [length] of the paths ``x`` ``(P, n_free)`` at times ``t``."""
        coef = self.coefficients(x)
        mat = self.positions_matrix(t)  # (T, N)
        return self.start + np.einsum("pan,tn->pta", coef, mat)

    def length(self, x):
        """Path length ``(P,)`` [length] over ``[0, t_goal]``.

        Exact for linear paths (straight between breakpoints); for curved ones the polyline
        through 2001 samples, which is below the true length by ``O(1/2001^2)`` relative.
        """
        coef = self.coefficients(x)
        pts = np.einsum("pan,ln->pla", coef, self._length_basis)
        return np.hypot(*np.diff(pts, axis=1).transpose(2, 0, 1)).sum(axis=1)

    def speed_bound(self, x):
        """Upper bound on the robot's speed [length/s] over ``[0, t_goal]``, per path ``(P,)``.

        The derivative of a B-spline is a B-spline whose coefficients are
        ``(order - 1) (c_{i+1} - c_i) / (t_{i+order} - t_{i+1})``; the basis is unclamped at
        the start, so an implicit zero coefficient (the start itself) precedes ``c_1``.  By
        the convex-hull property the velocity lies in the hull of those coefficient vectors,
        so the largest of their norms bounds the speed.  For the paper's linear paths it is
        the exact top speed.  After ``t_goal`` the robot is still.
        """
        coef = self.coefficients(x)  # (P, 2, N)
        order = self.order
        if order == 1:
            return np.zeros(coef.shape[0])
        coef = np.concatenate([np.zeros(coef.shape[:2] + (1,)), coef], axis=2)
        i = np.arange(-1, self.n_basis - 1)
        span = self.knots[i + order] - self.knots[i + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            d = (order - 1) * np.diff(coef, axis=2) / np.where(span > 0, span, np.inf)
        return np.hypot(d[:, 0], d[:, 1]).max(axis=1)


def paper_path(scenario):
    """The paper's family (:meth:`SplinePath.paper`) with the scenario's start and goal."""
    return SplinePath.paper(start=scenario.start, goal=scenario.goal)


#: Path families by name: ``name -> factory(scenario, **options) -> PathFamily``.  The
#: command line's ``--path`` choices read this.
PATH_FAMILIES = {"paper": paper_path}


def register_path_family(name, factory):
    """Add ``factory(scenario, **options) -> PathFamily`` to :data:`PATH_FAMILIES`."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string (got {name!r})")
    if not callable(factory):
        raise TypeError(f"factory must be callable (got {factory!r})")
    PATH_FAMILIES[name] = factory
    return factory


def get_path(name, scenario, **options):
    """Build the registered family ``name`` for ``scenario`` (a ValueError lists the names)."""
    if name not in PATH_FAMILIES:
        raise ValueError(f"path must be one of {tuple(PATH_FAMILIES)} (got {name!r})")
    return check_horizon(PATH_FAMILIES[name](scenario, **options), scenario)


def check_horizon(path, scenario):
    """``path`` if it arrives by the scenario's horizon, else a ValueError naming both."""
    if path.t_goal > scenario.horizon * (1 + 1e-12):
        raise ValueError(f"the path family arrives at t_goal = {path.t_goal:g} s, after the "
                         f"scenario's horizon of {scenario.horizon:g} s: every path must "
                         f"arrive by the horizon")
    return path


def resolve_path(scenario, path=None):
    """``path``, or the paper's family for ``scenario`` when it is ``None``; horizon checked.

    A string names a registered family (:data:`PATH_FAMILIES`).
    """
    if path is None:
        path = paper_path(scenario)
    elif isinstance(path, str):
        return get_path(path, scenario)
    elif not isinstance(path, PathFamily):
        raise TypeError(f"path must be a PathFamily, a registered name or None "
                        f"(got {type(path).__name__})")
    return check_horizon(path, scenario)
