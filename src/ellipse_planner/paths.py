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

from .checks import positive, real_array, register
from .fixed_order import matmul

__all__ = [
    "MAX_CONTROL_POINTS",
    "MAX_ORDER",
    "MAX_STEPS",
    "POSITION_RTOL",
    "POWER_BASIS_MAX_ORDER",
    "PATH_FAMILIES",
    "BSplinePath",
    "PathFamily",
    "SplinePath",
    "bspline_path",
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
    #: The start time [s]: the path is at ``start`` at ``t0`` (and, for the samples and the
    #: certificate, before it).  Families that cannot start later keep 0.
    t0 = 0.0
    #: The velocity at ``t0`` [length/s] the path must join (``None``: free).
    start_velocity = None
    #: ``"goal"``: every path ends at ``goal`` and waits there; ``"free"``: the end point is
    #: a decision variable and a cost-to-go prices the distance left (:meth:`end_points`).
    terminal = "goal"
    #: The local refinement and the space-time lattice (:mod:`ellipse_planner.refine`) can
    #: work on this family: what ``plan``'s seed stage asks, instead of testing a class.
    supports_refinement = False
    #: The objective's cost when none is asked for (:data:`~ellipse_planner.objective.COSTS`).
    default_cost = "length"

    def starting(self, t0, start, start_velocity=None, *, terminal=None, t_goal=None):
        """The same family started at time ``t0`` [s] from ``start`` [length] with
        ``start_velocity`` [length/s], arriving by ``t_goal`` (default its own), for
        replanning; families that cannot raise ValueError saying so."""
        if float(t0) == self.t0 and start_velocity is None and terminal in (None, "goal") \
                and t_goal in (None, self.t_goal) \
                and np.array_equal(np.asarray(start, dtype=float), self.start):
            return self
        raise ValueError(f"{type(self).__name__} starts at t = 0 from its start at rest and "
                         f"ends at the goal: use BSplinePath to plan from another moment")

    def warm_start(self, previous, x):
        """Parameters of this family for the path ``x`` of the family ``previous`` (a warm
        start, ``plan(x0=...)``), clipped to this family's bounds when planning.  Default:
        ``x`` itself when the two families have the same parameters (the same class and
        number), else a ValueError."""
        x = np.asarray(x, dtype=float).ravel()
        if type(previous) is type(self) and previous.n_free == self.n_free:
            return self.check_x(x)[0]
        raise ValueError(f"{type(self).__name__} cannot warm-start from a "
                         f"{type(previous).__name__} path")

    def end_points(self, x):
        """Where each path ends ``(P, 2)`` [length]: the goal unless ``terminal == "free"``."""
        return np.broadcast_to(self.goal, (self.check_x(x).shape[0], 2))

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

    def position_error(self, x):
        """A bound [length] on how far :meth:`positions` of each path ``x`` may be from the
        exact curve at any time, ``(P,)``: ``POSITION_RTOL`` times the path's scale (default
        ``max(1, |start|, |goal|)``; the splines use their control points).  A certificate
        proves clearance beyond it (:func:`~ellipse_planner.certify.certify`)."""
        scale = max(1.0, float(np.abs(self.start).max()), float(np.abs(self.goal).max()))
        return np.full(self.check_x(x).shape[0], POSITION_RTOL * scale)

    def check_one(self, x):
        """One path's parameters ``(n_free,)``: :meth:`check_x`, and a ValueError unless
        ``x`` is a single path."""
        x = self.check_x(x)
        if x.shape[0] != 1:
            raise ValueError(f"x must be one path of shape ({self.n_free},) (got {x.shape})")
        return x[0]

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

    default_cost = "paper"  # the paper's PL + CF + ||x|| (§4)

    def __init__(self, knots=(0.0, 2.0, 4.0, 6.0, 8.0, 10.0), order=2, start=(0.0, 0.0),
                 goal=(1.0, 1.0), t_goal=None):
        knots = np.asarray(knots, dtype=float)
        if isinstance(order, bool) or int(order) != order:
            raise ValueError(f"order must be an integer >= 1 (got {order!r})")
        order = int(order)
        if order < 2:
            raise ValueError(f"order must be >= 2 (got {order}; order 1 would jump between "
                             f"coefficients)")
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
        # A knot repeated ``order`` times or more makes the spline jump there (it is
        # C^(order - 1 - multiplicity)), and no speed bound covers a jump: refused up to the
        # arrival (after it the robot waits, whatever the basis does).
        values, counts = np.unique(knots, return_counts=True)
        jumps = values[(counts >= order) & (values <= self.t_goal)]
        if jumps.size:
            times = f"{order - 1} time{'s' * (order > 2)}"
            raise ValueError(f"knots: {jumps[0]:g} is repeated "
                             f"{counts[values == jumps[0]][0]} times; at order {order} a "
                             f"knot may repeat at most {times} before t_goal, or the path "
                             f"jumps there")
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

    def position_error(self, x):
        """:meth:`PathFamily.position_error`: the positions are ``start + sum_i c_i B_i`` with
        scipy's basis (de Boor's recursion; the functions sum to at most 1), so the scale is
        ``max(1, |start| + max_i |c_i|)``."""
        coef = np.abs(self.coefficients(x)).max(axis=(1, 2))
        return POSITION_RTOL * np.maximum(1.0, np.abs(self.start).max() + coef)

    def length(self, x):
        """Path length ``(P,)`` [length] over ``[0, t_goal]``.

        Exact for linear paths (straight between breakpoints); for curved ones the polyline
        through 2001 samples, which is below the true length by ``O(1/2001^2)`` relative.
        """
        return self.length_of_coefficients(self.coefficients(x))

    def length_of_coefficients(self, coef):
        """:meth:`length` from full coefficients ``(P, 2, N)`` (:meth:`coefficients`)."""
        pts = np.einsum("pan,ln->pla", coef, self._length_basis)
        d = pts[:, 1:] - pts[:, :-1]  # np.diff's own operation, without its overhead
        return np.hypot(d[..., 0], d[..., 1]).sum(axis=1)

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
        # span = 0 only where ``order`` knots coincide, which __init__ refuses before t_goal
        # (a jump); after it the robot waits.
        with np.errstate(divide="ignore", invalid="ignore"):
            d = (order - 1) * np.diff(coef, axis=2) / np.where(span > 0, span, np.inf)
        return np.hypot(d[:, 0], d[:, 1]).max(axis=1)


def _span_polynomials(knots, order):
    """Per knot span ``j``, the ``order`` B-splines non-zero there as polynomials of the offset
    ``u`` into the span: ``C[j, m, l]`` is the coefficient of ``u^m`` in ``B_{j + l}``.

    Built by the Cox-de Boor recursion on the polynomials themselves (each step multiplies by
    a linear factor in ``u``), so with element-wise arithmetic only: no linear solve, whose
    rounding would depend on the LAPACK kernel and whose conditioning worsens with the order.
    """
    breaks = np.unique(knots)
    out = np.zeros((breaks.size - 1, order, order))
    for j in range(breaks.size - 1):
        i = int(np.searchsorted(knots, breaks[j], side="right")) - 1  # knots[i] <= s < knots[i+1]
        left = breaks[j]
        polys = [np.eye(1, order)[0]]  # degree 0: B_i = 1 on the span
        for r in range(1, order):
            new = []
            for q in range(i - r, i + 1):  # B_{q, r} from B_{q, r-1} and B_{q+1, r-1}
                acc = np.zeros(order)
                lo = q - (i - r + 1)  # index of B_{q, r-1} in polys (absent when < 0)
                if lo >= 0:
                    c = polys[lo] / (knots[q + r] - knots[q])  # (s - k_q) = u + (left - k_q)
                    acc += c * (left - knots[q])
                    acc[1:] += c[:-1]
                if lo + 1 < len(polys):
                    c = polys[lo + 1] / (knots[q + r + 1] - knots[q + 1])  # k - s = (k - left) - u
                    acc += c * (knots[q + r + 1] - left)
                    acc[1:] -= c[:-1]
                new.append(acc)
            polys = new
        out[j] = np.array(polys).T
    return out


#: The highest order whose basis :class:`BSplinePath` evaluates from the span polynomials of
#: :func:`_span_polynomials` (Horner's rule on the power basis, fast).  Their conditioning
#: worsens with the order: measured against scipy's ``BSpline`` on random control polygons
#: in the unit square, the largest position error is 7e-16 at order 4, 4e-14 at 8, 2e-12 at
#: 12, 3e-10 at 16, 2e-8 at 20, 5e-4 at 30 and 24 at 40 (issue 21).  Above it the basis
#: comes from the Cox-de Boor triangle (:func:`_cox_de_boor`), de Boor's stable recursion
#: of convex combinations, accurate at every order.
POWER_BASIS_MAX_ORDER = 8
#: The largest order and number of control points :class:`BSplinePath` accepts: beyond them
#: the refinement's dense Newton steps and the lattice's fits grow past a planning cycle's
#: seconds, with nothing gained for a path from start to goal.
MAX_ORDER = 16
MAX_CONTROL_POINTS = 64
#: The stated accuracy of ``positions``: within ``POSITION_RTOL * max(1, max |P_i|)``
#: [length] of the exact curve, ``P_i`` the control points (or the coefficients and the
#: start of a :class:`SplinePath`).  Checked against scipy's ``BSpline`` in the tests;
#: :func:`~ellipse_planner.certify.certify` proves clearance beyond it
#: (:meth:`PathFamily.position_error`).
POSITION_RTOL = 1e-12


def _cox_de_boor(knots, order, s, first):
    """The ``order`` B-splines non-zero on each sample's span, ``(S, order)``: values at
    ``s`` (S,) of ``B_first .. B_{first + order - 1}``, ``first`` (S,) the span's first one
    (``knots[first + order - 1] <= s < knots[first + order]``, or ``s`` at the last knot).

    The triangle of The NURBS Book's algorithm A2.2 (de Boor's recursion), vectorised over
    the samples: each new value is a convex combination of the last ones, so the rounding
    stays at a few units in the last place whatever the order, and element-wise arithmetic
    only (no BLAS).
    """
    s = np.asarray(s, dtype=float)
    i = np.asarray(first) + order - 1  # knots[i] <= s < knots[i + 1]
    vals = np.zeros((s.size, order))
    vals[:, 0] = 1.0
    left = np.zeros((s.size, order))
    right = np.zeros((s.size, order))
    for r in range(1, order):
        left[:, r] = s - knots[i + 1 - r]
        right[:, r] = knots[i + r] - s
        saved = np.zeros(s.size)
        for q in range(r):
            temp = vals[:, q] / (right[:, q + 1] + left[:, r - q])
            vals[:, q] = saved + right[:, q + 1] * temp
            saved = left[:, r - q] * temp
        vals[:, r] = saved
    return vals


def _cox_de_boor_derivative(knots, order, s, first):
    """``d/ds`` of :func:`_cox_de_boor`'s functions, ``(S, order)``: from the order below,
    ``B'_{g,k} = (k - 1) (B_{g,k-1} / (t_{g+k-1} - t_g) - B_{g+1,k-1} / (t_{g+k} - t_{g+1}))``."""
    first = np.asarray(first)
    low = _cox_de_boor(knots, order - 1, s, first + 1)  # B_{first+1 .. first+order-1, k-1}
    g = first[:, None] + np.arange(order)
    lo = knots[g + order - 1] - knots[g]  # (S, order)
    hi = knots[g + order] - knots[g + 1]
    a = np.zeros((first.size, order))
    b = np.zeros((first.size, order))
    a[:, 1:] = low  # B_{g, k-1}
    b[:, :-1] = low  # B_{g+1, k-1}
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(lo > 0, a / lo, 0.0) - np.where(hi > 0, b / hi, 0.0)
    return (order - 1) * out


#: The 16-point Gauss-Legendre rule on ``[-1, 1]``: its positive nodes and their weights (the
#: negative nodes mirror them), the doubles nearest the roots of ``P_16`` and their weights
#: computed to 50 digits.  Written out, not taken from ``numpy.polynomial.legendre.leggauss``,
#: whose eigenvalue solver runs in LAPACK: the nodes' last bits, and so the refinement's,
#: could follow the BLAS kernel.
_GAUSS_LEGENDRE_16 = (
    (0.09501250983763744, 0.1894506104550685),
    (0.2816035507792589, 0.18260341504492358),
    (0.45801677765722737, 0.16915651939500254),
    (0.6178762444026438, 0.14959598881657674),
    (0.755404408355003, 0.12462897125553388),
    (0.8656312023878318, 0.09515851168249279),
    (0.9445750230732326, 0.062253523938647894),
    (0.9894009349916499, 0.027152459411754096),
)
#: Sub-intervals of ``[0, 1]`` in the length's quadrature, at least: each knot span is split
#: into ``ceil(128 / spans)`` equal ones, so 16 x 128 = 2048 nodes (or a few more), the
#: resolution of the 2049-point polyline this quadrature replaced.  A point where the path
#: stands still needs it (:func:`_length_quadrature`).
_LENGTH_SUBINTERVALS = 128


def _length_quadrature(knots, order):
    """The nodes of a clamped spline's length quadrature, by knot span (:meth:`BSplinePath.length`).

    The length is ``int_0^1 |p'(s)| ds`` and on each knot span ``p'`` is a polynomial of
    degree ``order - 2``, so the speed is smooth there except where ``p' = 0``.  Each span is
    split into ``ceil(128 / spans)`` equal sub-intervals with the 16-point Gauss-Legendre rule
    on each; for ``order == 2`` the speed is constant on each span and one node per span (its
    midpoint) is exact.  The basis derivatives at the nodes are scipy's ``BSpline``
    (de Boor's recursion, element-wise, no BLAS), which stays accurate at high orders where
    the power-basis polynomials of :func:`_span_polynomials` lose digits (at order 20, a
    relative 1e-10 of the length against 1e-16).

    Returns
    -------
    first : ndarray of int (J, order)
        Per span, the indices of the ``order`` basis functions non-zero there.
    local : ndarray (J, S, order)
        Their derivatives ``dB/ds`` at the span's ``S`` nodes [1 / unit s].
    weights : ndarray (J, S)
        The nodes' weights [unit s]; they sum to 1.
    """
    breaks = np.unique(knots)
    spans, n = breaks.size - 1, knots.size - order
    if order == 2:
        u, w, per_span = np.array([0.5]), np.array([1.0]), 1
    else:
        x, wx = np.array(_GAUSS_LEGENDRE_16).T
        u = np.r_[0.5 - 0.5 * x[::-1], 0.5 + 0.5 * x]  # on [0, 1]
        w = 0.5 * np.r_[wx[::-1], wx]
        per_span = -(-_LENGTH_SUBINTERVALS // spans)
    width = np.diff(breaks)[:, None, None] / per_span  # (J, 1, 1) [unit s]
    left = breaks[:-1, None, None] + width * np.arange(per_span)[None, :, None]  # (J, K, 1)
    s = (left + width * u).reshape(spans, -1)  # (J, S)
    weights = np.broadcast_to(width * w, (spans, per_span, w.size)).reshape(spans, -1)
    dense = BSpline(knots, np.eye(n), order - 1).derivative()(s.ravel()).reshape(spans, -1, n)
    # knots[i] <= s < knots[i + 1] on span j: B_{i - order + 1} .. B_i are the non-zero ones
    last = np.searchsorted(knots, breaks[:-1], side="right") - 1
    first = last[:, None] - (order - 1) + np.arange(order)
    local = np.ascontiguousarray(np.take_along_axis(dense, first[:, None, :], axis=2))
    return first, local, weights


class BSplinePath(PathFamily):
    """Clamped B-splines from ``start`` to ``goal`` with a fixed or free arrival time.

    ``p(t) = sum_i P_i B_i(t / T)`` on the clamped uniform knot vector of the given ``order``
    on ``[0, 1]`` (``order`` knots at 0 and at 1, the rest equally spaced), so ``P_0 = start`` and
    ``P_{n-1} = goal`` are the path's ends and the robot reaches the goal at the arrival time
    ``T``, then waits there.  The robot stops there at once: the velocity at arrival is
    ``Q_{n-2}``, which is not zero unless the last two control points coincide, so the
    speed jumps to zero at ``T`` (no acceleration bound is imposed or proved).  The free
    parameters are the interior control points ``P_1 .. P_{n-2}`` [length], bounded to the
    domain, and, with ``free_arrival``, ``T`` itself [s] as the last parameter, bounded by
    ``[t_min, t_goal]``.

    Beyond the paper (§4 uses order 2 on a fixed unclamped basis, :class:`SplinePath`): any
    order and number of control points, C^(order - 2) smooth paths, free timing.

    Parameters
    ----------
    order : int
        >= 2 (degree ``order - 1``; 4 is cubic).  Order 1 would jump between control points.
    control_points : int
        ``n``, all control points including the start and the goal: ``n >= max(order, 3)``.
    start, goal : (float, float)
        [length].
    t_goal : float
        The arrival time [s] (fixed arrival), or its upper bound (free arrival).
    free_arrival : bool
        Make ``T`` a decision variable in ``[t_min, t_goal]``.
    t_min : float, optional
        Lower bound of a free arrival [s]; default ``t_goal / 20``.

    Notes
    -----
    Velocity is a B-spline of order ``order - 1`` with control points
    ``Q_i = (order - 1) (P_{i+1} - P_i) / (u_{i+order} - u_{i+1}) / T``; by the convex-hull property
    ``max_i |Q_i|`` bounds the speed on the whole interval (:meth:`speed_bound`), the bound a
    speed limit and :func:`~ellipse_planner.certify.certify` use.
    """

    def __init__(self, order=4, control_points=6, *, start=(0.0, 0.0), goal=(1.0, 1.0),
                 t_goal=7.0, free_arrival=False, t_min=None, t0=0.0, start_velocity=None,
                 terminal="goal"):
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 2:
            raise ValueError(f"order must be an integer >= 2 (got {order!r}; order 1 would "
                             f"jump between control points)")
        n = control_points
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
            raise ValueError(f"control_points must be an integer >= 3, start and goal "
                             f"included (got {control_points!r})")
        if n < order:
            raise ValueError(f"control_points must be >= the order: a clamped spline of order "
                             f"{order} needs at least {order} control points (got {n})")
        if order > MAX_ORDER:
            raise ValueError(f"order must be <= {MAX_ORDER} (got {order}): higher orders are "
                             f"not planned or certified here (paths.MAX_ORDER)")
        if n > MAX_CONTROL_POINTS:
            raise ValueError(f"control_points must be <= {MAX_CONTROL_POINTS} (got {n}; "
                             f"paths.MAX_CONTROL_POINTS)")
        self.order, self.degree, self.n_control = int(order), int(order) - 1, int(n)
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        for name, pt in (("start", self.start), ("goal", self.goal)):
            if pt.shape != (2,) or not np.all(np.isfinite(pt)):
                raise ValueError(f"{name} must be a finite (x, y) pair (got {pt!r})")
        t0 = float(t0)
        if not np.isfinite(t0):
            raise ValueError(f"t0 must be a finite time [s] (got {t0!r})")
        if not (np.isfinite(t_goal) and t_goal > t0):
            raise ValueError(f"t_goal must be a finite time > t0 = {t0:g} [s] (got {t_goal!r})")
        self.t0 = t0
        self.t_goal = float(t_goal)
        self.free_arrival = bool(free_arrival)
        self.t_min = t0 + (self.t_goal - t0) / 20 if t_min is None else float(t_min)
        if self.free_arrival and not t0 < self.t_min < self.t_goal:
            raise ValueError(f"t_min must be in (t0 = {t0:g}, t_goal = {self.t_goal:g}) s "
                             f"(got {t_min!r})")
        if start_velocity is not None:
            start_velocity = np.asarray(start_velocity, dtype=float)
            if start_velocity.shape != (2,) or not np.all(np.isfinite(start_velocity)):
                raise ValueError(f"start_velocity must be a finite (vx, vy) pair [length/s] "
                                 f"(got {start_velocity!r})")
        self.start_velocity = start_velocity
        if terminal not in ("goal", "free"):
            raise ValueError(f"terminal must be 'goal' or 'free' (got {terminal!r})")
        self.terminal = terminal
        # The control points that are decision variables: P_1 follows from a start velocity,
        # the last one is free only with a free terminal.
        self._first = 1 if start_velocity is None else 2
        self._last = n - 2 if terminal == "goal" else n - 1
        if self._last < self._first:
            raise ValueError(f"control_points = {n} leaves no free control point with a start "
                             f"velocity and the goal fixed: use at least 4")
        order = self.order
        inner = np.linspace(0.0, 1.0, n - order + 2)[1:-1]
        self.knots = np.r_[np.zeros(order), inner, np.ones(order)]  # in normalised time s = t / T
        self.n_free = 2 * (self._last - self._first + 1) + int(self.free_arrival)
        # Per knot span, the ``order`` basis functions that are non-zero there as polynomials of the
        # offset into the span: a fast evaluation at any times (:func:`_span_polynomials`).
        self._breaks = np.unique(self.knots)
        self._poly = _span_polynomials(self.knots, order)
        # Length: Gauss-Legendre quadrature of the speed per knot span (:meth:`length`).  The
        # refinement's Newton method takes the span-local pieces (:meth:`length_and_gradient`),
        # a population the dense basis ``dB/ds`` (n, Q) at all the nodes.
        first, local, weights = _length_quadrature(self.knots, order)
        self._speed_weights = weights  # (J, S) [unit s]
        self._speed_local_t = np.ascontiguousarray(np.swapaxes(local, 1, 2))  # (J, order, S)
        dense = np.zeros(local.shape[:2] + (n,))
        np.put_along_axis(dense, first[:, None, :], local, axis=2)
        self._speed_basis_t = np.ascontiguousarray(dense.reshape(-1, n).T)  # (n, Q)
        # The Hessian's basis products dB_l dB_k at the nodes, one per pair l <= k of a span's
        # functions (the Hessian is symmetric), and where each span's gradient and Hessian
        # entries go in the flat (n, 2) and (n, 2, n, 2) arrays, for one np.bincount each (a
        # sum in a fixed order).  The Hessian's entries come as (J, pair, [xx, xy, yx, yy]),
        # then the off-diagonal pairs' (l < k) again for their mirror images.
        pl, pk = np.triu_indices(order)
        self._speed_pairs = np.ascontiguousarray(
            np.swapaxes(local[:, :, pl] * local[:, :, pk], 1, 2))  # (J, pairs, S)
        self._speed_mirror = pl != pk
        self._grad_index = (2 * first[:, :, None] + np.arange(2)).ravel()
        rows = 2 * first[:, pl, None] + np.array([0, 0, 1, 1])  # (J, pairs, 4)
        cols = 2 * first[:, pk, None] + np.array([0, 1, 0, 1])
        self._hess_index = np.r_[(rows * (2 * n) + cols).ravel(),
                                 (cols * (2 * n) + rows)[:, self._speed_mirror].ravel()]

    @property
    def supports_refinement(self):
        """The refinement and the lattice plan from t = 0, from rest, to the goal."""
        return self.t0 == 0.0 and self.start_velocity is None and self.terminal == "goal"

    def starting(self, t0, start, start_velocity=None, *, terminal=None, t_goal=None):
        """The same family (order, control points, timing) started at ``t0`` [s] from
        ``start`` with ``start_velocity``: the second control point then follows from the
        velocity (``P_1 = P_0 + v0 D / c_0``, ``D`` the duration), so a replanned path joins
        the executed one with continuous velocity.  ``t_goal`` (absolute, the arrival or
        its bound) defaults to the family's, ``terminal`` too; a free arrival's lower bound
        is kept when it is after ``t0``."""
        t0 = float(t0)
        t_goal = self.t_goal if t_goal is None else float(t_goal)
        terminal = self.terminal if terminal is None else terminal
        if (t0, t_goal, terminal) == (self.t0, self.t_goal, self.terminal) \
                and start_velocity is None and self.start_velocity is None \
                and np.array_equal(np.asarray(start, dtype=float), self.start):
            return self  # the family as it is
        t_min = None
        if self.free_arrival and t0 < self.t_min < t_goal:
            t_min = self.t_min
        return BSplinePath(self.order, self.n_control, start=start, goal=self.goal,
                           t_goal=t_goal, free_arrival=self.free_arrival, t_min=t_min,
                           t0=t0, start_velocity=start_velocity, terminal=terminal)

    def __repr__(self):
        timing = (f"arrival in [{self.t_min:g}, {self.t_goal:g}] s" if self.free_arrival
                  else f"arrival at {self.t_goal:g} s")
        more = "" if self.t0 == 0.0 else f", t0={self.t0:g}"
        if self.start_velocity is not None:
            more += f", start_velocity={tuple(self.start_velocity.tolist())}"
        if self.terminal != "goal":
            more += f", terminal={self.terminal!r}"
        return (f"BSplinePath(order={self.order}, control_points={self.n_control}, {timing}, "
                f"start={tuple(self.start.tolist())}, goal={tuple(self.goal.tolist())}{more})")

    def _local(self, s):
        """First non-zero basis index ``(S,)`` and the ``order`` values ``(S, order)`` at ``s``."""
        s = np.clip(np.asarray(s, dtype=float).ravel(), 0.0, 1.0)
        j = np.clip(np.searchsorted(self._breaks, s, side="right") - 1, 0,
                    self._breaks.size - 2)
        if self.order > POWER_BASIS_MAX_ORDER:  # de Boor's recursion: accurate at any order
            return j, _cox_de_boor(self.knots, self.order, s, j)
        u = s - self._breaks[j]
        # Horner's rule on the span's polynomials: vals = sum_m u^m C[j, m, :]
        coef = self._poly[j]  # (S, k, k): [power, function]
        vals = coef[:, -1].copy()
        for m in range(self.order - 2, -1, -1):
            vals *= u[:, None]
            vals += coef[:, m]
        return j, vals

    def _basis(self, s):
        """Dense basis ``(S, n)`` at normalised times ``s`` in [0, 1]."""
        return self.dense_basis(*self._local(s))

    def local_basis(self, s):
        """The basis at normalised times ``s`` (clipped to [0, 1]) as its non-zero part: the
        first non-zero function's index ``(S,)`` and the ``order`` values from it
        ``(S, order)`` (:meth:`dense_basis` spreads them out)."""
        return self._local(s)

    def dense_basis(self, first, vals):
        """The dense basis ``(S, n)`` from :meth:`local_basis`'s ``first`` and ``vals``."""
        out = np.zeros((first.size, self.n_control))
        out[np.arange(first.size)[:, None], first[:, None] + np.arange(self.order)] = vals
        return out

    def local_positions(self, first, vals, pts):
        """``dense_basis(first, vals) @ pts`` for a control polygon ``pts`` ``(n, 2)``:
        ``(S, 2)``, with the same bits as :func:`~ellipse_planner.fixed_order.matmul` gives
        on the dense basis (its zero terms add exact zeros), from the ``order`` non-zero terms
        only, added in the same order."""
        acc = vals[:, :1] * pts[first]
        for i in range(1, self.order):
            acc += vals[:, i:i + 1] * pts[first + i]
        return acc

    def basis_at(self, s):
        """Dense basis ``(S, n)`` at normalised times ``s`` in [0, 1] (clipped)."""
        return self._basis(s)

    def basis_derivative_at(self, s):
        """``d/ds`` of every basis function at ``s``, ``(S, n)``."""
        s = np.clip(np.asarray(s, dtype=float).ravel(), 0.0, 1.0)
        j = np.clip(np.searchsorted(self._breaks, s, side="right") - 1, 0,
                    self._breaks.size - 2)
        if self.order > POWER_BASIS_MAX_ORDER:  # de Boor's recursion: accurate at any order
            dvals = _cox_de_boor_derivative(self.knots, self.order, s, j)
        else:
            u = s - self._breaks[j]
            # Horner's rule on the derivative's coefficients m C[j, m, :] (element-wise only)
            coef = self._poly[j]
            dvals = (self.order - 1) * coef[:, -1]
            for m in range(self.order - 2, 0, -1):
                dvals = dvals * u[:, None] + m * coef[:, m]
        return self.dense_basis(j, dvals)

    def derivative_factors(self):
        """``c_i = (order - 1) / (u_{i+order} - u_{i+1})``: velocity control points are
        ``c_i (P_{i+1} - P_i) / T``."""
        order = self.order
        return (order - 1) / (self.knots[order:order + self.n_control - 1]
                              - self.knots[1:self.n_control])

    def length_and_gradient(self, pts, hessian=False, smoothing=0.0, gradient=True):
        """:meth:`length` of one control polygon ``(n, 2)`` and its gradient ``(n, 2)``; with
        ``hessian``, also its Hessian ``(n, 2, n, 2)``.

        ``smoothing`` ``eps`` [length / unit s] replaces the speed ``|d|`` at each node of the
        quadrature by ``sqrt(|d|^2 + eps^2) - eps``, which is smooth where the path stands
        still (``d = 0``, where ``|d|`` has a kink: a path that waits) and lies between
        ``|d| - eps`` and ``|d|``, so the length drops by less than ``eps`` [length] (the
        weights sum to 1).  (Before the quadrature, ``eps`` was [length] per segment of a
        2049-point polyline: the same smoothing is 2048 times that per unit s.)  The gradient is
        ``sum_q w_q e_q^T dB_q`` and the Hessian ``sum_q w_q (I - e_q e_q^T) / f_q (x)
        dB_q dB_q^T`` over the nodes ``q``, with ``f_q`` the smoothed speed plus ``eps``,
        ``e_q = d_q / f_q`` and ``dB_q`` the basis derivatives there.

        Every product is in a fixed order (:mod:`~ellipse_planner.fixed_order`), span by span
        (only ``order`` basis functions are non-zero on each), and the entries are added up
        by ``np.bincount``, in a fixed order too: the refinement that calls this must not
        depend on the BLAS kernel's rounding.  With ``gradient=False`` only the length is
        returned (the same bits), for a line search's trial points.
        """
        pts = np.asarray(pts, dtype=float)
        n, eps = self.n_control, float(smoothing)
        spans, nodes = self._speed_weights.shape
        w = self._speed_weights.ravel()
        # (the basis as a transposed view: matmul then takes its columns without a copy)
        vel = matmul(self._speed_basis_t.T, pts)  # (Q, 2) [length / unit s]
        f = vel[:, 0] * vel[:, 0]
        f += vel[:, 1] * vel[:, 1]
        if eps:
            f += eps * eps
        np.sqrt(f, out=f)
        total = float(np.add.reduce(w * (f - eps)))
        if not gradient:
            return total
        safe = np.where(f > 0, f, 1.0)
        e = vel / safe[:, None]
        parts = matmul(self._speed_local_t, (e * w[:, None]).reshape(spans, nodes, 2))
        grad = np.bincount(self._grad_index, weights=parts.ravel(), minlength=2 * n)
        if not hessian:
            return total, grad.reshape(n, 2)
        inv = np.where(f > 0, w / safe, 0.0)
        ex, ey = e[:, 0], e[:, 1]
        m = np.empty((spans, 3, nodes))  # [xx, xy, yy] of w (I - e e^T) / f
        m[:, 0] = ((1.0 - ex * ex) * inv).reshape(spans, nodes)
        m[:, 1] = (-(ex * ey) * inv).reshape(spans, nodes)
        m[:, 2] = ((1.0 - ey * ey) * inv).reshape(spans, nodes)
        blocks = matmul(self._speed_pairs, m.transpose(0, 2, 1))[..., [0, 1, 1, 2]]
        hess = np.bincount(self._hess_index,
                           weights=np.r_[blocks.ravel(), blocks[:, self._speed_mirror].ravel()],
                           minlength=4 * n * n)
        return total, grad.reshape(n, 2), hess.reshape(n, 2, n, 2)

    def bounds(self, domain):
        """Free control points inside the domain; the arrival in ``[t_min, t_goal]``."""
        xmin, xmax, ymin, ymax = domain
        m = self._last - self._first + 1
        out = [(xmin, xmax)] * m + [(ymin, ymax)] * m
        if self.free_arrival:
            out.append((self.t_min, self.t_goal))
        return out

    def control_polygon(self, x):
        """All control points ``(P, n, 2)`` [length], start and goal included (and the one a
        start velocity sets)."""
        x = self.check_x(x)
        m = self._last - self._first + 1
        free = np.stack([x[:, :m], x[:, m:2 * m]], axis=-1)  # (P, m, 2)
        P = x.shape[0]
        parts = [np.broadcast_to(self.start, (P, 1, 2))]
        if self.start_velocity is not None:  # p'(t0) = c_0 (P_1 - P_0) / D
            D = self.arrival_time(x) - self.t0
            c0 = self.derivative_factors()[0]
            parts.append((self.start + self.start_velocity * (D / c0)[:, None])[:, None, :])
        parts.append(free)
        if self.terminal == "goal":
            parts.append(np.broadcast_to(self.goal, (P, 1, 2)))
        return np.concatenate(parts, axis=1)

    def control_polygon_one(self, x):
        """:meth:`control_polygon` of one path ``x`` ``(n_free,)`` that is already checked:
        ``(n, 2)``, the same values, without the checks and the stacking (the local
        refinement calls this once per function value)."""
        m = self._last - self._first + 1
        out = np.empty((self.n_control, 2))
        out[0] = self.start
        if self.start_velocity is not None:  # p'(t0) = c_0 (P_1 - P_0) / D
            D = (x[-1] if self.free_arrival else self.t_goal) - self.t0
            out[1] = self.start + self.start_velocity * (D / self.derivative_factors()[0])
        out[self._first:self._last + 1, 0] = x[:m]
        out[self._first:self._last + 1, 1] = x[m:2 * m]
        if self.terminal == "goal":
            out[-1] = self.goal
        return out

    def end_points(self, x):
        if self.terminal == "goal":
            return super().end_points(x)
        return self.control_polygon(x)[:, -1]

    def warm_start(self, previous, x):
        """The path ``x`` of ``previous`` (any family), shifted in time onto this one: the
        same arrival time (absolute, clipped to this family's bounds) and the free control
        points fitted by least squares to ``previous``'s positions on 400 times from this
        family's ``t0`` to the arrival (the start, a start velocity's control point and the
        goal are this family's own).  From the same family and start it returns ``x``."""
        x = np.asarray(x, dtype=float).ravel()
        if previous is self:
            return self.check_x(x)[0]
        prev_arrival = float(previous.arrival_time(x[None])[0])
        if self.free_arrival:
            T = float(np.clip(prev_arrival, self.t_min, self.t_goal))
        else:
            T = self.t_goal
        t = np.linspace(self.t0, T, 400)
        target = previous.positions(x[None], t)[0]  # (400, 2)
        basis = self._basis((t - self.t0) / (T - self.t0))  # (400, n)
        probe = np.zeros(self.n_free)
        if self.free_arrival:
            probe[-1] = T
        fixed = self.control_polygon(probe[None])[0]  # the fixed points, free ones at 0
        free = basis[:, self._first:self._last + 1]  # (400, m)
        rhs = target - basis @ fixed
        sol, *_ = np.linalg.lstsq(free, rhs, rcond=None)  # (m, 2)
        out = np.r_[sol[:, 0], sol[:, 1], [T] if self.free_arrival else []]
        return out

    def arrival_time(self, x):
        x = self.check_x(x)
        return x[:, -1].copy() if self.free_arrival else np.full(x.shape[0], self.t_goal)

    def linear_basis(self, t):
        """The basis at times ``t`` when the arrival is fixed; ``None`` when it is free."""
        if self.free_arrival:
            return None
        return self._basis((np.asarray(t, dtype=float) - self.t0) / (self.t_goal - self.t0))

    def coefficients(self, x):
        """Offsets of the control points from the start ``(P, 2, n)`` (``linear_basis``)."""
        return (self.control_polygon(x) - self.start).transpose(0, 2, 1)

    def positions(self, x, t):
        pts = self.control_polygon(x)  # (P, n, 2)
        t = np.asarray(t, dtype=float).ravel()
        if not self.free_arrival:
            s = (t - self.t0) / (self.t_goal - self.t0)
            return np.einsum("tn,pna->pta", self._basis(s), pts)
        T = self.arrival_time(x) - self.t0  # the durations [s]
        if self.order > POWER_BASIS_MAX_ORDER:
            # de Boor's basis at each path's own normalised times, then the span's points
            sn = np.clip(((t[None, :] - self.t0) / T[:, None]).ravel(), 0.0, 1.0)
            first, vals = self._local(sn)
            rows = np.repeat(np.arange(pts.shape[0]), t.size)[:, None]
            local = pts[rows, first[:, None] + np.arange(self.order)]  # (P T, order, 2)
            out = vals[:, 0, None] * local[:, 0]  # a sum in a fixed order (no BLAS, no SIMD)
            for m in range(1, self.order):
                out += vals[:, m, None] * local[:, m]
            out[sn >= 1.0] = np.repeat(pts[:, -1], t.size, axis=0)[sn >= 1.0]
            return out.reshape(pts.shape[0], t.size, 2)
        # Each path is a polynomial in the offset u into each knot span: coefficients
        # A[p, j, m] = sum_l C[j, m, l] P[p, j + l] (P, J, k, 2), then Horner's rule per sample.
        order, spans = self.order, self._poly.shape[0]
        local = pts[:, np.arange(spans)[:, None] + np.arange(order)]  # (P, J, order, 2)
        coef = np.einsum("jml,pjla->pjma", self._poly, local).reshape(-1, order, 2)
        sn = np.clip(((t[None, :] - self.t0) / T[:, None]).ravel(), 0.0, 1.0)
        j = np.clip(np.searchsorted(self._breaks, sn, side="right") - 1, 0, spans - 1)
        u = (sn - self._breaks[j])[:, None]
        a = coef[np.repeat(np.arange(pts.shape[0]) * spans, t.size) + j]  # (P T, order, 2)
        out = a[:, -1]
        for m in range(order - 2, -1, -1):
            out = out * u + a[:, m]
        # waiting: exactly the end point, not a rounding of it
        out[sn >= 1.0] = np.repeat(pts[:, -1], t.size, axis=0)[sn >= 1.0]
        return out.reshape(pts.shape[0], t.size, 2)

    def velocities(self, x, t):
        """Velocities ``(P, T, 2)`` [length/s] of the paths ``x`` at times ``t`` [s]: zero
        before ``t0`` and after the arrival (the robot stands), ``d/dt`` in between (the
        one-sided value from the right at ``t0``, so that a path started there with this
        velocity joins it continuously)."""
        pts = self.control_polygon(x)  # (P, n, 2)
        t = np.asarray(t, dtype=float).ravel()
        D = self.arrival_time(x) - self.t0  # (P,) [s]
        s = (t[None, :] - self.t0) / D[:, None]  # (P, T)
        dB = self.basis_derivative_at(s.ravel()).reshape(s.shape + (self.n_control,))
        d = np.einsum("ptn,pna->pta", dB, pts)  # (P, T, 2) [length / unit s]
        moving = (s >= 0.0) & (s < 1.0)
        return np.where(moving[..., None], d / D[:, None, None], 0.0)

    def position_error(self, x):
        """:meth:`PathFamily.position_error`: ``POSITION_RTOL * max(1, max_i |P_i|)``, the
        curve being in the control points' convex hull (the power basis up to
        ``POWER_BASIS_MAX_ORDER``, de Boor's recursion above it; module constants)."""
        return POSITION_RTOL * np.maximum(1.0, np.abs(self.control_polygon(x)).max(axis=(1, 2)))

    def derivative_control_points(self, x):
        """Control points of the velocity ``(P, n - 1, 2)`` [length/s] (class Notes)."""
        q = self.derivative_factors()[None, :, None] * np.diff(self.control_polygon(x), axis=1)
        return q / (self.arrival_time(x) - self.t0)[:, None, None]

    def speed_bound(self, x):
        """``max_i |Q_i|``: a bound on the speed over the whole interval [length/s]."""
        return np.hypot(*self.derivative_control_points(x).transpose(2, 0, 1)).max(axis=1)

    def length(self, x):
        """Path length [length]: Gauss-Legendre quadrature of the speed ``|dp/ds|`` over
        ``s`` in ``[0, 1]``, 16 nodes on each of ``ceil(128 / spans)`` equal parts of each knot
        span (:func:`_length_quadrature`); exact for order 2.

        Measured against scipy's ``quad`` of the exact speed (``scipy.interpolate.BSpline``),
        relative errors, orders 2 to 20, up to 8 spans more than the order (in brackets the
        2049-point polyline with a Richardson step that this replaced):

        - smooth paths: 3e-16 or below (3e-10; and 7e-5 at order 2 when the knots missed its
          grid);
        - where the path stands still (``p' = 0``) the speed has a kink, and the error falls
          only as the square of the node spacing.  Three equal consecutive control points:
          3e-10 or below (2e-8) where the path stops at a knot (a span's end) or only slows
          down, but up to 2e-5 (9e-6) where, at order 9 or more with many spans, they make it
          turn back inside a span; a cusp inside a span (``p'(s0) = 0``): 1e-7 to 4e-6 (8e-8
          to 6e-6); the lattice seed's fits (:func:`~ellipse_planner.refine.fit_to_samples`,
          which wait): 1e-7 or below (1.3e-7), and those refined: 3e-9 or below (3e-9);
        - random control polygons in the unit square (sharp turns, near-cusps): up to 3e-6
          (4e-6).
        """
        # (contiguous operands: matmul on strided views falls off BLAS and is 100x slower)
        pts = np.ascontiguousarray(np.moveaxis(self.control_polygon(x), 2, 0))  # (2, P, n)
        vel = pts @ self._speed_basis_t  # (2, P, Q) [length / unit s]
        vel *= vel  # in place: fresh (P, Q) temporaries cost more than the arithmetic
        speed = vel[0]
        speed += vel[1]
        return np.sqrt(speed, out=speed) @ self._speed_weights.ravel()


def paper_path(scenario):
    """The paper's family (:meth:`SplinePath.paper`) with the scenario's start and goal."""
    return SplinePath.paper(start=scenario.start, goal=scenario.goal)


def bspline_path(scenario, *, order=4, control_points=7, free_arrival=True, t_goal=None,
                 t_min=None):
    """A :class:`BSplinePath` for the scenario: its start and goal, arrival by its horizon.

    ``t_goal`` defaults to the horizon with a free arrival and to the paper's 7 s (or the
    horizon, if earlier) with a fixed one.
    """
    if t_goal is None:
        t_goal = scenario.horizon if free_arrival else min(7.0, scenario.horizon)
    return BSplinePath(order, control_points, start=scenario.start, goal=scenario.goal,
                       t_goal=t_goal, free_arrival=free_arrival, t_min=t_min)


#: Path families by name: ``name -> factory(scenario, **options) -> PathFamily``.  The
#: command line's ``--path`` choices read this.
PATH_FAMILIES = {"paper": paper_path, "bspline": bspline_path}


def register_path_family(name, factory):
    """Add ``factory(scenario, **options) -> PathFamily`` to :data:`PATH_FAMILIES`.

    The name must not be taken: like every registry of the package (safe sets, minimizers,
    the gallery, uncertainty models), this one refuses a duplicate rather than replace the
    family silently.
    """
    if not callable(factory):
        raise TypeError(f"factory must be callable (got {factory!r})")
    return register(PATH_FAMILIES, name, factory, "path family")


def get_path(name, scenario, **options):
    """Build the registered family ``name`` for ``scenario`` (a ValueError lists the names)."""
    if name not in PATH_FAMILIES:
        raise ValueError(f"path must be one of {tuple(PATH_FAMILIES)} (got {name!r})")
    return check_horizon(PATH_FAMILIES[name](scenario, **options), scenario)


def check_window(window, path, horizon):
    """``(t0, t1)`` [s] of a window to prove or study: the given one (two finite times,
    ``t0 < t1``) or, for ``None``, the family's start to ``horizon``."""
    if window is None:
        t0, t1 = float(path.t0), float(horizon)
    else:
        w = real_array("window", window)
        if w.shape != (2,) or not np.all(np.isfinite(w)):
            raise ValueError(f"window must be (t0, t1), two finite times [s] (got {window!r})")
        t0, t1 = float(w[0]), float(w[1])
    if not t0 < t1:
        raise ValueError(f"window must have t0 < t1 (got t0 = {t0:g}, t1 = {t1:g} s)")
    return t0, t1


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
