"""Safe sets tighter than the paper's box: the hull polygon and the rotation-split union.

The paper (§3.1) plans against a rectangle aligned with the nominal rotation.  Here are two
outer approximations of the exact uncertain set

    S = union over |theta_U| <= theta_bound of  C(theta_U),
    C(phi) = R(theta + phi) E  (+)  [-h, h] x [-k, k],

that are tighter, both built from the support function and both *circumscribed* (they
contain ``S`` by construction, with no sampling of ``theta_U`` anywhere):

``"box"``
    The paper's rectangle (:func:`~ellipse_planner.geometry.uncertain_box`).
``"hull"``
    A polygon circumscribing the convex hull of ``S``: the intersection of the supporting
    half-planes ``{p : n . (p - c) <= H(n)}`` at ``K = n_directions`` unit normals ``n``.
``"exact"``
    The non-convex ``S`` itself, to within the polygons: ``theta_U``'s interval is cut into
    ``J = n_rotations`` equal pieces ``I_j``, and the set is the union over ``j`` of the
    polygon circumscribing ``conv(union over phi in I_j of C(phi))``, intersected with the
    hull polygon.  As ``J, K -> infinity`` it tends to ``S``.

The support function, in closed form
------------------------------------
Support functions of a union take the maximum, of a Minkowski sum add.  The support of the
ellipse ``R(psi) E`` in the unit direction at angle ``beta`` is
``sqrt(a^2 cos^2(beta - psi) + b^2 sin^2(beta - psi))``, that of the rectangle is
``h |cos beta| + k |sin beta|``.  The normals here *rotate with the nominal ellipse*:
``beta = theta(t) + alpha`` with fixed body angles ``alpha_i = 2 pi i / K``.  Then the
ellipse term's maximum over ``phi`` in an interval ``[lo, hi]`` is the maximum of
``g(s) = sqrt(a^2 cos^2 s + b^2 sin^2 s)`` over ``s`` in ``[alpha - hi, alpha - lo]``, which
:func:`~ellipse_planner.geometry.ellipse_extent` gives *exactly* (its critical points are the
multiples of pi/2).  So

    H_i(t) = ellipse_extent(a, b, alpha_i - hi, alpha_i - lo)
             + h |cos(theta(t) + alpha_i)| + k |sin(theta(t) + alpha_i)|

is the exact support of the union over ``[lo, hi]``; no rotation sampling is involved, so no
padding for it is needed (a sampled maximum would need ``|a - b| delta / 2`` for sample
spacing ``delta``: ``|d g / d s| <= |a - b|``, attained at ``cos^2 s = b / (a + b)``).  Each
half-plane contains the set, so their intersection does.  The only approximation is the
polygon's corners (over-coverage ``O(1/K^2)``).  For ``alpha = 0`` and ``pi/2`` the supports
are exactly the paper's ``a_rb`` and ``b_rb``: the paper's box is this construction with
``K = 4``.  With ``K`` a multiple of 4 the hull polygon is the box cut by more half-planes,
so box ⊇ hull ⊇ exact; the code makes that hold in floating point too, by evaluating the
box's half-planes with the box's own formula and intersecting.

All the sets are centrally symmetric about the nominal centre (each ``C(phi)`` is), so the
half-planes come in pairs and the tests use ``|n . (p - c)| <= H``.

Margin function (the obstacle function's convention: positive inside, in length units):

    box:   min(a_rb - |u|, b_rb - |v|)                          (u, v: body frame)
    hull:  min(box, min_i (H_i - |n_i . (p - c)|))
    exact: min(hull, max_j min_i (H_ij - |n_i . (p - c)|))

Lipschitz bound in time (for :func:`~ellipse_planner.certify.certify`): every set's
clearance changes at most as fast as :meth:`SafeSet.lipschitz` says, with terms for the
obstacle's motion and rotation and for uncertainty bounds that change with time; the
derivation is in that method's docstring, once.

One interface, one registry
---------------------------
Each set is a :class:`SafeSet`: its :meth:`~SafeSet.grid` precomputes a
:class:`SafeSetGrid` of the obstacles on a time grid (the half-plane tables), its
:meth:`~SafeSet.values` is the margin function, :meth:`~SafeSet.inside` the containment test
the objective refines with, :meth:`~SafeSet.clearance` and :meth:`~SafeSet.lipschitz` what
:func:`~ellipse_planner.certify.certify` needs, and :meth:`~SafeSet.radius` the radial
function for areas and drawings.  :data:`SAFE_SETS` maps names to instances; the command
line's choices, the notebook panels' options and the docs read it.  A new safe set is one
subclass plus one :func:`register_safe_set`.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np

from .checks import check_count, lookup, nonneg, nonneg_number, register
from .geometry import body_frame, ellipse_extent, ellipse_extent_pieces, uncertain_box
from .scenario_model import boxes

__all__ = [
    "N_DIRECTIONS",
    "N_ROTATIONS",
    "SAFE_SETS",
    "BoxSet",
    "ExactSet",
    "HullSet",
    "SafeSet",
    "SafeSetGrid",
    "get_safe_set",
    "register_safe_set",
    "safe_set_area",
    "safe_set_radius",
    "safe_set_value",
]

#: Points per block of :meth:`SafeSet.clearance` (:func:`~ellipse_planner.certify.certify`'s
#: rounds can hold a million): about 50 MB of the exact set's tables at a time.
CLEARANCE_BLOCK = 8192
N_DIRECTIONS = 32  # K: normals of the hull polygon (a multiple of 4, so the box's are among them)
N_ROTATIONS = 8    # J: pieces of theta_U's interval for the "exact" set
_BOX_COS, _BOX_SIN = np.array([1.0, 0.0]), np.array([0.0, 1.0])  # box normals (body frame)


def _check_counts(n_directions, n_rotations):
    n_directions = check_count("n_directions", n_directions, 4)
    if n_directions % 4:
        raise ValueError(f"n_directions must be a multiple of 4, >= 4 (got {n_directions!r})")
    return n_directions, check_count("n_rotations", n_rotations, 1)


def _alphas(n_directions, with_box):
    """Body angles of one normal per symmetric pair, in [0, pi); the box's 0, pi/2 optional."""
    i = np.arange(n_directions // 2)
    if not with_box:
        i = i[(i != 0) & (i != n_directions // 4)]
    return 2.0 * np.pi * i / n_directions


def _supports(a, b, theta, h, k, alpha, lo, hi):
    """Exact support ``H`` of the union over ``phi in [lo, hi]``.

    Shape ``theta.shape + alpha.shape``; ``lo``, ``hi`` broadcast against ``alpha``;
    ``theta`` is the nominal rotation [rad].
    """
    return _plus_centre(ellipse_extent(a, b, alpha - hi, alpha - lo), theta, h, k, alpha)


def _plus_centre(ell, theta, h, k, alpha):
    """The supports ``ell`` of the rotated ellipse plus the centre's box ``h``, ``k`` along
    the world directions ``theta + alpha``."""
    alpha = np.asarray(alpha, dtype=float)
    theta = np.asarray(theta, dtype=float)
    beta = theta.reshape(theta.shape + (1,) * alpha.ndim) + alpha
    return ell + h * np.abs(np.cos(beta)) + k * np.abs(np.sin(beta))


def _piece_supports(a, b, theta, h, k, alpha, edges):
    """:func:`_supports` of every rotation piece between consecutive ``edges`` (``(..., J +
    1)``, non-decreasing), the same bits as ``_supports(a, b, theta, h, k, alpha[None, :],
    edges[..., :-1, None], edges[..., 1:, None])``: shape ``theta.shape + (J, K)``, with each
    edge's extent computed once (:func:`~ellipse_planner.geometry.ellipse_extent_pieces`)."""
    return _plus_centre(ellipse_extent_pieces(a, b, alpha, edges), theta, h, k, alpha[None, :])


def _bounds(obstacle, t, n_axes, n_axes_angle=None):
    """An obstacle's ``(h, k, theta_bound)`` for :func:`_supports`: three floats when its
    uncertainty is constant (the paper's case, the same bits as ever), else arrays shaped
    ``t.shape + (1,) * n_axes`` (``n_axes_angle`` for ``theta_bound``, default the same) that
    broadcast against that many trailing table axes."""
    if obstacle.constant_bounds is not None:
        return obstacle.constant_bounds
    n_axes_angle = n_axes if n_axes_angle is None else n_axes_angle
    return tuple(np.reshape(v, np.shape(t) + (1,) * n)
                 for v, n in zip(obstacle.bounds(t), (n_axes, n_axes, n_axes_angle),
                                 strict=True))


def _rotation_edges(theta_bound, n_rotations):
    """The ends of the ``J`` equal pieces of ``[-theta_bound, theta_bound]`` along a last
    axis, made non-decreasing: for a bound of a few subnormals ``linspace`` can round a
    step backwards, and every piece must have ``lo <= hi`` (otherwise the same numbers)."""
    edges = np.linspace(-theta_bound, theta_bound, n_rotations + 1, axis=-1)
    return np.maximum.accumulate(edges, axis=-1)


def _slab_penalty(support, cos, sin, u, v):
    """Inside penalty ``1 / sum_i z_i^-2`` of the polygon ``{|n_i . p| <= H_i}`` and its
    partial derivatives along ``u`` and ``v``, where the ``z_i`` are the ``2 D`` slacks
    ``H_i -+ n_i . p`` (``support`` ``(..., D)``, ``n_i = (cos_i, sin_i)``).

    Zero outside (some ``z_i <= 0``); inside it lies between ``min z^2 / (2 D)`` and
    ``min z^2``, and it is smooth everywhere inside, the diagonals to the corners included
    (a penalty on ``min z`` has a kink there).  Its gradient ``2 P^2 z_i^-3`` per slack tends to
    zero at the boundary, so the penalty is continuously differentiable across it too.  Only
    element-wise arithmetic and last-axis sums: the same bits on every CPU
    (:mod:`~ellipse_planner.fixed_order`).
    """
    proj = u[..., None] * cos + v[..., None] * sin
    z = np.concatenate([support - proj, support + proj], axis=-1)  # (..., 2 D)
    inside = (z > 0).all(axis=-1)
    zs = np.where(inside[..., None], z, 1.0)
    with np.errstate(over="ignore", divide="ignore"):
        pen = np.where(inside, 1.0 / np.add.reduce(1.0 / (zs * zs), axis=-1), 0.0)
        # dP/dz_i = 2 P^2 / z_i^3 = 2 (P / z_i)^2 / z_i, which cannot overflow (P <= z_i^2)
        r = pen[..., None] / zs
        dz = np.where(inside[..., None], 2.0 * r * r / zs, 0.0)
    d = dz[..., cos.size:] - dz[..., :cos.size]  # d proj: -1 on H - proj, +1 on H + proj
    return pen, np.add.reduce(d * cos, axis=-1), np.add.reduce(d * sin, axis=-1)


def _polygon_radius(rel, alpha, support):
    """Radius of the centrally symmetric polygon ``{|n_i . p| <= H_i}`` in body directions."""
    with np.errstate(divide="ignore"):
        return (support / np.abs(np.cos(rel - alpha))).min(axis=-1)


class SafeSetGrid:
    """Several obstacles' safe set on one time grid: what the objective and certify read.

    Built by :meth:`SafeSet.grid`.  Points are tested in each obstacle's *body frame*
    ``(u, v)``: centred on the nominal centre, rotated by the nominal rotation.

    Attributes
    ----------
    safe_set : SafeSet
    t : ndarray (T,)
        Times [s].
    margin : float
        Growth of the set [length] (already added to every support below).
    xc, yc, theta, cos, sin : ndarray (O, T)
        Nominal centres [length] and rotations [rad] (and their cosine and sine).
    half_u, half_v : ndarray (O, T)
        Half-widths [length] of a body-frame rectangle containing the grown set (for the
        box, the box itself): the objective's broad phase and first test.
    tables : dict
        Whatever else the safe set keeps (arrays with leading axes ``(O, T)``).
    """

    def __init__(self, safe_set, obstacles, t, margin):
        self.safe_set, self.margin = safe_set, float(margin)
        self.t = t = np.asarray(t, dtype=float)
        xc, yc, theta, a_out, b_out, cos, sin = _frames(safe_set, obstacles, t)
        self.xc, self.yc, self.theta, self.cos, self.sin = xc, yc, theta, cos, sin
        self.half_u, self.half_v = a_out + self.margin, b_out + self.margin
        self.tables = {}

    def body(self, px, py, o, ti):
        """Body-frame coordinates ``(u, v)`` of world points of obstacles ``o`` at ``t[ti]``."""
        dx, dy = px - self.xc[o, ti], py - self.yc[o, ti]
        return body_frame(dx, dy, self.cos[o, ti], self.sin[o, ti])

    def values(self, u, v, o, ti):
        """Margin function (positive inside) at body-frame points of obstacles ``o`` at
        ``t[ti]`` (index arrays broadcasting with ``u`` and ``v``)."""
        return self.safe_set.values(self, u, v, o, ti)


#: [bytes] the frames :func:`_frames` keeps for reuse (least recently used dropped first)
FRAME_CACHE_BYTES = 128 * 2**20
_FRAME_CACHE = OrderedDict()
_FRAME_LOCK = threading.Lock()


def _frames(safe_set, obstacles, t):
    """Every obstacle's :meth:`SafeSet.frame` at times ``t``, stacked ``(O, T)``: ``xc, yc,
    theta, half_u, half_v`` before any margin, and ``cos``, ``sin`` of ``theta``.

    A plan builds these for the same times once per margin (the objective at each margin, the
    sets themselves, the goal's wait), and one frame per obstacle and time costs a box
    formula with its argument checks: on 200 obstacles, over a second a plan.  So the arrays
    are kept, read-only, for the same safe set, the same obstacle objects (by identity; an
    :class:`~ellipse_planner.scenario_model.Obstacle` is frozen) and the same times (bit for
    bit), up to :data:`FRAME_CACHE_BYTES`.  A reused array holds the bits a new computation
    would give: nothing else enters a frame.
    """
    obstacles = tuple(obstacles)
    key = (id(safe_set), tuple(map(id, obstacles)), t.size, t.tobytes())
    with _FRAME_LOCK:
        hit = _FRAME_CACHE.get(key)
        if hit is not None and hit[0] is safe_set and all(
                a is b for a, b in zip(hit[1], obstacles, strict=True)):
            _FRAME_CACHE.move_to_end(key)
            return hit[2]
    if type(safe_set).frame is SafeSet.frame:  # the paper's box: every obstacle's at once
        xc, yc, theta, a_out, b_out = boxes(obstacles, t)
    else:
        shape = (len(obstacles), t.size)
        xc, yc, theta, a_out, b_out = (np.empty(shape) for _ in range(5))
        for i, o in enumerate(obstacles):
            xc[i], yc[i], theta[i], a_out[i], b_out[i] = safe_set.frame(o, t)
    arrays = (xc, yc, theta, a_out, b_out, np.cos(theta), np.sin(theta))
    for arr in arrays:
        arr.setflags(write=False)
    size = sum(arr.nbytes for arr in arrays)
    if size <= FRAME_CACHE_BYTES:
        with _FRAME_LOCK:
            _FRAME_CACHE[key] = (safe_set, obstacles, arrays, size)
            total = sum(entry[3] for entry in _FRAME_CACHE.values())
            while total > FRAME_CACHE_BYTES:
                total -= _FRAME_CACHE.popitem(last=False)[1][3]
    return arrays


class SafeSet:
    """Interface of a safe set: a region around each obstacle that contains every admissible
    ellipse, for the objective (sampled), certify (continuous time) and the figures.

    A safe set is a subclass with a ``name`` and a ``summary`` that implements
    :meth:`values` (and, if it needs more than the paper's box, :meth:`prepare` and
    :meth:`radius`), registered with :func:`register_safe_set`.  Containment of the exact
    uncertain set is the subclass's promise; the registry's property tests check it for
    every registered set.

    The defaults describe the paper's box: :meth:`frame` is the box's centre, rotation and
    half-widths, :meth:`lipschitz` the box's bound from :mod:`ellipse_planner.certify`.
    """

    name = None
    summary = ""
    #: False when the set *is* the rectangle of :meth:`frame`: the objective then skips
    #: :meth:`inside` after its rectangle test.
    refines = True

    def frame(self, obstacle, t):
        """``(xc, yc, theta, half_u, half_v)`` at times ``t``: the nominal centre and rotation,
        and a body-frame rectangle containing the set (default: the paper's box)."""
        return obstacle.box(t)

    def grid(self, obstacles, t, margin=0.0):
        """:class:`SafeSetGrid` of ``obstacles`` at times ``t``, grown by ``margin`` [length]."""
        grid = SafeSetGrid(self, obstacles, t, nonneg_number("margin", margin))
        self.prepare(grid, obstacles)
        return grid

    def prepare(self, grid, obstacles):
        """Fill ``grid.tables`` with what :meth:`values` needs (default: nothing)."""

    def values(self, grid, u, v, o, ti):
        """Margin function at body-frame points: positive inside, in length units."""
        raise NotImplementedError

    def inside(self, grid, u, v, o, ti):
        """Inside the set, for points already inside the rectangle of :meth:`frame`."""
        return self.values(grid, u, v, o, ti) > 0

    def values_and_gradient(self, grid, u, v, o, ti, eps=1e-7):
        """:meth:`values` and its partial derivatives along ``u`` and ``v`` (body frame).

        Default: central differences with step ``eps`` [length]; a set with a closed form
        overrides it (the box does).
        """
        val = self.values(grid, u, v, o, ti)
        du = (self.values(grid, u + eps, v, o, ti) - self.values(grid, u - eps, v, o, ti))
        dv = (self.values(grid, u, v + eps, o, ti) - self.values(grid, u, v - eps, o, ti))
        return val, du / (2 * eps), dv / (2 * eps)

    def penalty(self, grid, u, v, o, ti, delta):
        """A penalty for being inside the set grown by ``delta`` [length], continuously
        differentiable in ``(u, v)``, and its partial derivatives along ``u`` and ``v``.

        For the smooth families' local refinement (:func:`~ellipse_planner.refine.refine`).
        Zero outside, positive inside, of the order of the squared depth.  Default
        ``max(values + delta, 0)^2``: as smooth as :meth:`values` is, which for a min or max of
        terms means not twice differentiable where the active term changes.  A set that is an
        intersection of slabs overrides it with :func:`_slab_penalty`, smooth inside.
        """
        val, du, dv = self.values_and_gradient(grid, u, v, o, ti)
        ex = np.maximum(val + delta, 0.0)
        return ex * ex, 2.0 * ex * du, 2.0 * ex * dv

    def clearance(self, obstacle, p, t, margin=0.0):
        """Clearance (minus the margin function, positive outside) of points ``p`` ``(n, 2)``
        at times ``t`` ``(n,)``, and their distance to the nominal centre.

        Evaluated in blocks of :data:`CLEARANCE_BLOCK` points (each point's value is its own,
        so the blocks give the same bits): a set whose tables hold a row per time (the exact
        set's supports under changing uncertainty take about 1.2 kB a time, five times that
        while they are computed) then needs memory for one block, not for all ``n``."""
        n = np.size(t)
        if n > CLEARANCE_BLOCK:
            parts = [self.clearance(obstacle, p[i:i + CLEARANCE_BLOCK],
                                    t[i:i + CLEARANCE_BLOCK], margin)
                     for i in range(0, n, CLEARANCE_BLOCK)]
            return tuple(np.concatenate(arrays) for arrays in zip(*parts, strict=True))
        grid = self.grid([obstacle], t, margin)
        idx = np.arange(np.size(t))
        u, v = grid.body(p[:, 0], p[:, 1], 0, idx)
        return -grid.values(u, v, 0, idx), np.hypot(p[:, 0] - grid.xc[0], p[:, 1] - grid.yc[0])

    def lipschitz(self, obstacle, v_rel, radius, t=None, half=0.0):
        """Bound ``L`` on ``|d clearance / dt|`` near the times ``t`` [s], given the relative
        speed ``v_rel`` [length/s] and a bound ``radius`` on the distance to the nominal
        centre [length], valid on the intervals ``[t - half, t + half]`` (arrays broadcast).

        The derivation (written here once; :mod:`ellipse_planner.certify` relies on it)
        -------------------------------------------------------------------------------
        Every registered set's clearance is a max or min of terms
        ``|n_i . (p - c)| - H_i(t)``: unit normals ``n_i`` that rotate with the nominal
        ellipse, at the body angles ``alpha_i``, and the supports

            H_i(t) = E_i(Theta(t)) + h(t) |cos(theta(t) + alpha_i)| + k(t) |sin(theta(t) + alpha_i)|

        with ``E_i`` the maximum of ``g(s) = sqrt(a^2 cos^2 s + b^2 sin^2 s)`` over an
        interval whose ends move with the rotation bound ``Theta(t)`` (the box: ``alpha = 0,
        pi/2`` and ``[-Theta, Theta]``; the exact set's pieces: ends ``-Theta + 2 Theta j / J``).
        A max or min of functions with one Lipschitz constant has that constant, so one term
        is enough:

        * ``|d/dt n_i . (p - c)| <= |p' - c'| + |p - c| |n_i'| <= v_rel + radius * omega``,
          since ``|n_i'| = |theta'| <= omega`` (the rotation's ``speed_bound()``);
        * through ``theta``: ``h |cos x| + k |sin x|`` is Lipschitz in ``x`` with constant
          ``sqrt(h^2 + k^2)``, so at most ``sqrt(h^2 + k^2) omega``, with ``h``, ``k`` the
          largest on the interval: at most ``h(t) + h_rate half``, likewise ``k``;
        * through ``h(t)``, ``k(t)``: ``|h'| |cos| + |k'| |sin| <= sqrt(h_rate^2 + k_rate^2)``
          (the model's :meth:`~ellipse_planner.uncertainty.Uncertainty.rates`);
        * through ``Theta(t)``: an interval's ends move at most ``theta_bound_rate``, and a
          maximum of ``g`` over an interval changes at most ``max |g'|`` times that, with
          ``|g'(s)| = |b^2 - a^2| |sin s cos s| / g(s) <= |a - b|`` (attained at
          ``cos^2 s = b / (a + b)``), so at most ``|a - b| theta_bound_rate`` (below the
          ``max(a, b) theta_bound_rate`` one might first write).

        So ``L = v_rel + (radius + sqrt(hbar^2 + kbar^2)) omega + sqrt(h_rate^2 + k_rate^2)
        + |a - b| theta_bound_rate``.  With constant uncertainty the last two terms vanish and
        ``hbar, kbar = h, k``: the paper's bound, computed as it always was (the same bits).
        A set built otherwise must override this method.

        ``t`` may be omitted only for constant uncertainty.
        """
        omega = obstacle.theta.speed_bound()
        held = obstacle.constant_bounds
        if held is not None:
            return v_rel + (radius + np.hypot(held[0], held[1])) * omega
        u = obstacle.uncertainty
        if t is None:
            raise ValueError(f"lipschitz: obstacle {obstacle.name!r}'s uncertainty changes "
                             f"with time, so the times t are needed")
        h_rate, k_rate, tb_rate = u.rates()
        h, k, _ = u.bounds(t)
        hk = np.hypot(h + h_rate * half, k + k_rate * half)
        return (v_rel + (radius + hk) * omega + np.hypot(h_rate, k_rate)
                + abs(obstacle.a - obstacle.b) * tb_rate)

    def radius(self, psi, a, b, theta, h, k, theta_bound):
        """Radial function: distance from the nominal centre to the boundary in world
        directions ``psi`` [rad] (scalar parameters; for areas and drawings)."""
        raise NotImplementedError

    def __repr__(self):
        return f"<safe set {self.name!r}: {self.summary}>"


class BoxSet(SafeSet):
    """The paper's rectangle (§3.1, :func:`~ellipse_planner.geometry.uncertain_box`)."""

    name = "box"
    summary = "the paper's box (§3.1)"
    refines = False

    def values(self, grid, u, v, o, ti):
        return np.minimum(grid.half_u[o, ti] - np.abs(u), grid.half_v[o, ti] - np.abs(v))

    def inside(self, grid, u, v, o, ti):
        return (np.abs(u) < grid.half_u[o, ti]) & (np.abs(v) < grid.half_v[o, ti])

    def values_and_gradient(self, grid, u, v, o, ti, eps=None):
        # min(a - |u|, b - |v|): the active side's -sign along its own axis
        au, av = grid.half_u[o, ti] - np.abs(u), grid.half_v[o, ti] - np.abs(v)
        side_u = au <= av
        return (np.minimum(au, av), np.where(side_u, -np.sign(u), 0.0),
                np.where(side_u, 0.0, -np.sign(v)))

    def penalty(self, grid, u, v, o, ti, delta):
        half = np.stack(np.broadcast_arrays(grid.half_u[o, ti], grid.half_v[o, ti]), axis=-1)
        return _slab_penalty(half + delta, _BOX_COS, _BOX_SIN, u, v)

    def clearance(self, obstacle, p, t, margin=0.0):
        # The paper's box in the form certify has always used (bit for bit).
        xc, yc, th, a_rb, b_rb = obstacle.box(t)
        dx, dy = p[:, 0] - xc, p[:, 1] - yc
        u, v = body_frame(dx, dy, np.cos(th), np.sin(th))
        g = np.maximum(np.abs(u) - a_rb - margin, np.abs(v) - b_rb - margin)
        return g, np.hypot(dx, dy)

    def radius(self, psi, a, b, theta, h, k, theta_bound):
        a_rb, b_rb = uncertain_box(a, b, theta, h, k, theta_bound)
        rel = np.asarray(psi, dtype=float)[..., None] - theta
        return _polygon_radius(rel, np.array([0.0, 0.5 * np.pi]), np.array([a_rb, b_rb]))


class HullSet(BoxSet):
    """Polygon circumscribing the convex hull of the exact set (module docstring)."""

    name = "hull"
    summary = "polygon circumscribing the hull of the exact uncertain set"
    refines = True

    def __init__(self, n_directions=N_DIRECTIONS):
        self.n_directions, _ = _check_counts(n_directions, 1)

    def prepare(self, grid, obstacles):
        al = _alphas(self.n_directions, with_box=False)
        grid.tables["cos_hull"], grid.tables["sin_hull"] = np.cos(al), np.sin(al)
        supports = np.empty(grid.theta.shape + al.shape)  # (O, T, D)
        for i, ob in enumerate(obstacles):
            h, k, tb = _bounds(ob, grid.t, 1)
            supports[i] = _supports(ob.a, ob.b, grid.theta[i], h, k, al, -tb, tb)
        grid.tables["supports_hull"] = supports + grid.margin

    def _hull_slack(self, grid, u, v, o, ti):
        tb = grid.tables
        proj = np.abs(u[..., None] * tb["cos_hull"] + v[..., None] * tb["sin_hull"])
        return tb["supports_hull"][o, ti] - proj  # (..., D)

    def values(self, grid, u, v, o, ti):
        box = BoxSet.values(self, grid, u, v, o, ti)
        return np.minimum(box, self._hull_slack(grid, u, v, o, ti).min(axis=-1))

    def inside(self, grid, u, v, o, ti):
        return (self._hull_slack(grid, u, v, o, ti) > 0).all(axis=-1)

    def clearance(self, obstacle, p, t, margin=0.0):
        return SafeSet.clearance(self, obstacle, p, t, margin)

    def values_and_gradient(self, grid, u, v, o, ti, eps=1e-7):
        return SafeSet.values_and_gradient(self, grid, u, v, o, ti, eps)

    def penalty(self, grid, u, v, o, ti, delta):
        # The box's two slabs and the hull's D: one polygon.
        half = np.stack(np.broadcast_arrays(grid.half_u[o, ti], grid.half_v[o, ti]), axis=-1)
        tb = grid.tables
        support = np.concatenate([half, tb["supports_hull"][o, ti]], axis=-1) + delta
        return _slab_penalty(support, np.r_[_BOX_COS, tb["cos_hull"]],
                             np.r_[_BOX_SIN, tb["sin_hull"]], u, v)

    def radius(self, psi, a, b, theta, h, k, theta_bound):
        rho = BoxSet.radius(self, psi, a, b, theta, h, k, theta_bound)
        rel = np.asarray(psi, dtype=float)[..., None] - theta
        al = _alphas(self.n_directions, with_box=False)
        hull = _supports(a, b, theta, h, k, al, -theta_bound, theta_bound)
        return np.minimum(rho, _polygon_radius(rel, al, hull))


class ExactSet(HullSet):
    """The non-convex exact set to within polygons: the union of the rotation pieces'
    polygons, cut by the hull (module docstring)."""

    name = "exact"
    summary = "union of the rotation pieces' polygons (the exact uncertain set, nearly)"

    def __init__(self, n_directions=N_DIRECTIONS, n_rotations=N_ROTATIONS):
        self.n_directions, self.n_rotations = _check_counts(n_directions, n_rotations)

    def prepare(self, grid, obstacles):
        super().prepare(grid, obstacles)
        al = _alphas(self.n_directions, with_box=True)
        grid.tables["cos_exact"], grid.tables["sin_exact"] = np.cos(al), np.sin(al)
        supports = np.empty(grid.theta.shape + (self.n_rotations, al.size))  # (O, T, J, K/2)
        for i, ob in enumerate(obstacles):
            h, k, tb = _bounds(ob, grid.t, 2, 0)
            edges = _rotation_edges(tb, self.n_rotations)  # (..., J + 1)
            supports[i] = _piece_supports(ob.a, ob.b, grid.theta[i], h, k, al, edges)
        grid.tables["supports_exact"] = supports + grid.margin

    def _pieces(self, grid, u, v, o, ti):
        tb = grid.tables
        proj = np.abs(u[..., None] * tb["cos_exact"] + v[..., None] * tb["sin_exact"])
        return (tb["supports_exact"][o, ti] - proj[..., None, :]).min(axis=-1).max(axis=-1)

    def penalty(self, grid, u, v, o, ti, delta):
        # The hull cut by a union of pieces, not one polygon: the default penalty.
        return SafeSet.penalty(self, grid, u, v, o, ti, delta)

    def values(self, grid, u, v, o, ti):
        return np.minimum(super().values(grid, u, v, o, ti), self._pieces(grid, u, v, o, ti))

    def inside(self, grid, u, v, o, ti):
        ok = super().inside(grid, u, v, o, ti)
        if ok.any():
            idx = np.nonzero(ok)
            o_b, ti_b = np.broadcast_arrays(o, ti, u)[:2]
            ok[idx] = self._pieces(grid, u[idx], v[idx], o_b[idx], ti_b[idx]) > 0
        return ok

    def radius(self, psi, a, b, theta, h, k, theta_bound):
        rho = super().radius(psi, a, b, theta, h, k, theta_bound)
        rel = np.asarray(psi, dtype=float)[..., None] - theta
        al = _alphas(self.n_directions, with_box=True)
        edges = _rotation_edges(theta_bound, self.n_rotations)
        pieces = np.stack([_polygon_radius(rel, al, _supports(a, b, theta, h, k, al, lo, hi))
                           for lo, hi in zip(edges[:-1], edges[1:], strict=True)])
        return np.minimum(rho, pieces.max(axis=0))


#: The registered safe sets, by name (the CLI's ``--safe-set`` choices, the widgets'
#: options and the docs read it).  Iterating gives the names.
SAFE_SETS = {}


def register_safe_set(safe_set):
    """Register a :class:`SafeSet` instance under its ``name`` and return it.

    A class is instantiated with no arguments.  The name must not be taken.
    """
    if isinstance(safe_set, type):
        safe_set = safe_set()
    if not isinstance(safe_set, SafeSet):
        raise TypeError(f"safe_set must be a SafeSet (got {type(safe_set).__name__})")
    return register(SAFE_SETS, safe_set.name, safe_set, "safe set")


def get_safe_set(safe_set):
    """The :class:`SafeSet` for a registered name (or an instance, returned as it is)."""
    return lookup(SAFE_SETS, safe_set, SafeSet, "safe_set")


for _cls in (BoxSet, HullSet, ExactSet):
    register_safe_set(_cls)


def _resolve(safe_set, n_directions, n_rotations):
    """The registered set, or a hull/exact built with non-default counts."""
    s = get_safe_set(safe_set)
    n_directions, n_rotations = _check_counts(n_directions, n_rotations)
    if (n_directions, n_rotations) == (N_DIRECTIONS, N_ROTATIONS):
        return s
    if type(s) is HullSet:
        return HullSet(n_directions)
    if type(s) is ExactSet:
        return ExactSet(n_directions, n_rotations)
    return s


def safe_set_value(obstacle, px, py, t, safe_set="box", *, margin=0.0,
                   n_directions=N_DIRECTIONS, n_rotations=N_ROTATIONS):
    """An obstacle's margin function at points ``(px, py)`` and times ``t`` (broadcast, 1-d t).

    Positive inside the safe set (grown by ``margin`` [length]), negative outside, in length
    units: the obstacle function's convention.  For ``"box"`` this is the paper's
    ``min(a_rb - |u|, b_rb - |v|)``.
    """
    s = _resolve(safe_set, n_directions, n_rotations)
    t = np.asarray(t, dtype=float)
    grid = s.grid([obstacle], t.ravel(), margin)
    ti = np.arange(t.size).reshape(t.shape)
    u, v = grid.body(np.asarray(px, dtype=float), np.asarray(py, dtype=float), 0, ti)
    return grid.values(u, v, 0, ti)


def safe_set_radius(psi, a, b, theta, h, k, theta_bound, safe_set="box", *,
                    n_directions=N_DIRECTIONS, n_rotations=N_ROTATIONS):
    """Radial function of a safe set (scalar parameters): distance from the nominal centre to
    its boundary in world directions ``psi`` [rad].

    Every safe set here is star-shaped about the centre (each polygon contains it), so this
    describes it exactly: for a centrally symmetric polygon ``{|n_i . p| <= H_i}`` the radius
    is ``min_i H_i / |n_i . (cos psi, sin psi)|``, and a union takes the maximum.
    """
    s = _resolve(safe_set, n_directions, n_rotations)
    a, b, h, k, tb = (float(nonneg(n, v)) for n, v in
                      (("a", a), ("b", b), ("h", h), ("k", k), ("theta_bound", theta_bound)))
    return s.radius(psi, a, b, float(theta), h, k, tb)


def safe_set_area(a, b, theta, h, k, theta_bound, safe_set="box", *, n_psi=4096, **counts):
    """Area of a safe set: exact ``4 a_rb b_rb`` for the box, else ``(1/2) integral rho^2``.

    The polygons' radial functions are smooth between vertices, so the periodic trapezoid rule
    on ``n_psi`` directions is accurate to about 1e-6 relative at the default (tested against
    the shoelace formula for the hull).
    """
    if get_safe_set(safe_set).name == "box" and not counts:
        a_rb, b_rb = uncertain_box(a, b, theta, h, k, theta_bound)
        return float(4.0 * a_rb * b_rb)
    n_psi = check_count("n_psi", n_psi, 8)
    psi = np.arange(n_psi) * (2.0 * np.pi / n_psi)
    rho = safe_set_radius(psi, a, b, theta, h, k, theta_bound, safe_set, **counts)
    return float(0.5 * (2.0 * np.pi / n_psi) * np.sum(rho * rho))
