"""Geometry of an ellipse whose centre and rotation are uncertain (paper §3.1).

An admissible ellipse has semi-axes ``a`` (along its own x-axis) and ``b``, centre
``(x_U, y_U)`` with ``|x_U| <= h``, ``|y_U| <= k`` (world axes) and rotation
``theta + theta_U`` with ``|theta_U| <= theta_bound``.  The *uncertain set* is the union of
all admissible ellipses:

    S = union over |theta_U| <= theta_bound of  R(theta + theta_U) E  (+)  [-h, h] x [-k, k]

where ``E`` is the axis-aligned ellipse, ``R`` a rotation and ``(+)`` the Minkowski sum.
Everything here is centred on the nominal centre (translation does not change sizes).

Functions
---------
uncertain_box
    The paper's rectangle (aligned with the nominal rotation), valid for every theta_bound.
world_aabb
    The exact world-axis-aligned bounding box of ``S``.
uncertain_set_radius, in_uncertain_set, uncertain_set_area
    The exact set ``S`` itself, through its radial function, with rigorous error brackets.

Units: lengths in the caller's unit (the paper's domain is the unit square), angles in [rad].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .checks import broadcast_shapes, check_box_params, finite, nonneg, real_array

__all__ = [
    "AreaEstimate",
    "Conservativeness",
    "body_frame",
    "conservativeness",
    "ellipse_extent",
    "ellipse_extent_pieces",
    "ellipse_points",
    "in_uncertain_set",
    "sample_admissible",
    "uncertain_box",
    "uncertain_set_area",
    "uncertain_set_radius",
    "world_aabb",
]

HALF_PI = 0.5 * np.pi


def _scalar(arr):
    """0-d arrays become numpy scalars, so scalar calls return plain numbers."""
    return arr[()] if arr.ndim == 0 else arr


def ellipse_extent(a, b, lo, hi):
    """Largest half-width along the reference x-axis of an ellipse rotated by any phi in [lo, hi].

    The half-width of an ellipse with semi-axes ``a`` (own x) and ``b`` rotated by ``phi`` is
    ``g(phi) = sqrt(a^2 cos^2 phi + b^2 sin^2 phi)`` (paper §3.1, the value of f_X2 at
    p_XCrit).  ``g^2 = b^2 + (a^2 - b^2) cos^2 phi`` has its critical points at multiples of
    pi/2, so the maximum over an interval is attained at an end or at a multiple of pi/2
    inside it; this is exact for any interval, including ones wider than pi/2, where the
    paper's ``max{a, g(Theta)}`` is too small when ``a < b`` (and its y counterpart
    ``max{b, ...}`` when ``a > b``).  The half-width along the reference y-axis is
    ``ellipse_extent(b, a, lo, hi)``.

    Parameters
    ----------
    a, b : array_like
        Semi-axes, >= 0.
    lo, hi : array_like
        Rotation interval [rad], ``lo <= hi``.  All four broadcast together.

    Returns
    -------
    ndarray or float
    """
    a = nonneg("a", a)
    b = nonneg("b", b)
    lo = finite("lo", lo)
    hi = finite("hi", hi)
    if (hi < lo).any():
        raise ValueError("rotation interval needs lo <= hi")
    return _scalar(_extent(a, b, _end_terms(a, b, lo), _end_terms(a, b, hi)))


def _end_terms(a, b, phi):
    """What :func:`_extent` needs of an interval's end ``phi`` [rad]: ``g(phi)^2``, and
    ``phi`` and ``phi - pi/2`` in units of pi."""
    return (a * np.cos(phi)) ** 2 + (b * np.sin(phi)) ** 2, phi / np.pi, (phi - HALF_PI) / np.pi


def _extent(a, b, lo, hi):
    """The largest ``g`` on ``[lo, hi]`` from its ends' :func:`_end_terms`: the larger end, or
    ``a`` if a multiple of pi lies inside, ``b`` if an odd multiple of pi/2 does."""
    (g2_lo, q_lo, r_lo), (g2_hi, q_hi, r_hi) = lo, hi
    best = np.maximum(g2_lo, g2_hi)
    best = np.where(np.ceil(q_lo) <= np.floor(q_hi), np.maximum(best, a * a), best)
    best = np.where(np.ceil(r_lo) <= np.floor(r_hi), np.maximum(best, b * b), best)
    return np.sqrt(best)


def ellipse_extent_pieces(a, b, alpha, edges):
    """:func:`ellipse_extent` along body angles ``alpha`` for the rotation pieces between
    consecutive ``edges``: ``ellipse_extent(a, b, alpha - edges[j + 1], alpha - edges[j])``
    for every piece ``j``, the same bits, with each edge's half-width computed once instead
    of twice (the exact safe set's pieces share their ends).

    Parameters
    ----------
    a, b : float
        Semi-axes, >= 0.
    alpha : array_like (K,)
        Body angles [rad].
    edges : array_like (..., J + 1)
        Non-decreasing rotation edges [rad] along the last axis, finite.

    Returns
    -------
    ndarray (..., J, K)
    """
    a = nonneg("a", a)
    b = nonneg("b", b)
    edges = finite("edges", edges)
    alpha = finite("alpha", alpha)
    if (np.diff(edges, axis=-1) < 0).any():
        raise ValueError("edges must be non-decreasing along their last axis")
    # (..., J + 1, K): the pieces' lower ends are the edges' terms [1:], their upper [:-1]
    terms = _end_terms(a, b, alpha - edges[..., None])
    return _extent(a, b, [x[..., 1:, :] for x in terms], [x[..., :-1, :] for x in terms])


def body_frame(dx, dy, c, s):
    """World offsets ``(dx, dy)`` from an ellipse's centre in its body frame, ``(u, v)``,
    for the rotation's cosine ``c`` and sine ``s``: ``u = dx c + dy s``, ``v = dy c - dx s``.

    The one body-frame transform of the package (the safe sets, the objective, the
    refinement, the distances): the same floating-point operations everywhere, so every
    caller gets the same bits for the same point.
    """
    return dx * c + dy * s, dy * c - dx * s


def uncertain_box(a, b, theta, h, k, theta_bound):
    """Half-widths of the paper's bounding rectangle of the uncertain ellipse (paper §3.1).

    The rectangle is centred on the nominal centre and aligned with the nominal rotation
    ``theta``; it contains every ellipse with centre offset ``|x_U| <= h``, ``|y_U| <= k``
    (world axes) and rotation offset ``|theta_U| <= theta_bound``.

    In the box frame a boundary point of an admissible ellipse has coordinate
    ``x_eR = f_X1(x_U, y_U) + f_X2(p, theta_U)`` with
    ``f_X1 = x_U cos(theta) + y_U sin(theta)`` and
    ``f_X2 = a cos(p) cos(theta_U) + b sin(p) sin(theta_U)`` (the paper's form; the
    parametrisation gives ``- b sin(p) sin(theta_U)``, the same set of values after
    ``p -> -p``, so the maxima agree; notebook 01 shows it).  The two terms depend on
    disjoint variables, so the paper's ``max(f1 + f2) <= max f1 + max f2`` is an equality and
    the box is tight (every side is touched by an admissible ellipse):

    * ``max f_X1 = h |cos theta| + k |sin theta|`` (a linear function on a rectangle peaks at
      a corner; the paper writes this as ``d_hk max|cos(Gamma - theta)|``);
    * ``max f_X2 = max over |theta_U| <= theta_bound of sqrt(a^2 cos^2 + b^2 sin^2)``, which is
      the paper's ``max{a, sqrt(a^2 cos^2 Theta + b^2 sin^2 Theta)}`` for ``Theta < pi/2`` and
      ``max(a, b)`` for ``Theta >= pi/2`` (the paper stops at ``pi/2``; see
      :func:`ellipse_extent`).

    ``b_rb`` is the same with ``f_Y1 = -x_U sin(theta) + y_U cos(theta)`` and ``a``, ``b``
    exchanged in the rotation term.  (The paper's ``theta_UN`` in ``max f_Y1`` is a slip for
    the nominal ``theta_N``.)

    Parameters
    ----------
    a, b : array_like
        Semi-axes of the ellipse, >= 0 (``a`` along the ellipse's own x-axis).
    theta : array_like
        Nominal rotation [rad].
    h, k : array_like
        Bounds on the centre offset along world x and y, >= 0.
    theta_bound : array_like
        Bound on the rotation offset [rad], >= 0 (the paper's capital Theta).
        All six arguments broadcast together.

    Returns
    -------
    a_rb, b_rb : ndarray or float
        Half-widths along the nominal ellipse's own x and y axes.

    Raises
    ------
    ValueError
        For NaN or negative ``a``, ``b``, ``h``, ``k``, ``theta_bound``, or non-finite
        ``theta``; the message names the argument.

    Examples
    --------
    The paper's Figure 1:

    >>> a_rb, b_rb = uncertain_box(5, 2, np.deg2rad(135), 0.5, 1.5, np.deg2rad(20))
    >>> print(f"{a_rb:.4f} {b_rb:.4f}")
    6.4142 3.9552
    """
    a, b, theta, h, k, theta_bound = check_box_params(a, b, theta, h, k, theta_bound)
    a_rb, b_rb = box_half_widths(a, b, theta, h, k, theta_bound)
    return _scalar(a_rb), _scalar(b_rb)


def box_half_widths(a, b, theta, h, k, theta_bound):
    """:func:`uncertain_box`'s arithmetic on arguments already checked (float arrays that
    broadcast, the bounds >= 0, ``theta`` finite): ``(a_rb, b_rb)`` as arrays, the same bits.

    For callers that check once and evaluate often (an obstacle's box at every time it is
    asked for: :meth:`~ellipse_planner.scenario_model.Obstacle.box`)."""
    c, s = np.abs(np.cos(theta)), np.abs(np.sin(theta))
    a_rb = h * c + k * s + _extent(a, b, _end_terms(a, b, -theta_bound),
                                   _end_terms(a, b, theta_bound))
    b_rb = h * s + k * c + _extent(b, a, _end_terms(b, a, -theta_bound),
                                   _end_terms(b, a, theta_bound))
    a_rb, b_rb = np.broadcast_arrays(a_rb, b_rb, theta)[:2]
    return np.array(a_rb), np.array(b_rb)


def world_aabb(a, b, theta, h, k, theta_bound):
    """Half-widths of the exact world-axis-aligned bounding box of the uncertain ellipse.

    The centre offsets are along the world axes, so they add ``h`` and ``k`` directly; the
    rotation term is the exact maximum of the rotated ellipse's half-width over the whole
    rotation interval ``[theta - theta_bound, theta + theta_bound]`` (:func:`ellipse_extent`).
    Not in the paper, which aligns its box with the nominal rotation instead.

    Parameters
    ----------
    a, b, theta, h, k, theta_bound : array_like
        As for :func:`uncertain_box`.

    Returns
    -------
    half_x, half_y : ndarray or float
        Half-widths along world x and y.
    """
    a, b, theta, h, k, theta_bound = check_box_params(a, b, theta, h, k, theta_bound)
    lo, hi = theta - theta_bound, theta + theta_bound
    half_x = h + ellipse_extent(a, b, lo, hi)
    half_y = k + ellipse_extent(b, a, lo, hi)
    return _scalar(np.asarray(half_x)), _scalar(np.asarray(half_y))


# --- the exact uncertain set -------------------------------------------------------------
#
# S is star-shaped about the nominal centre: every member C_phi = R(phi) E (+) Rect is convex
# and contains the centre, and a union of sets star-shaped about one point is star-shaped about
# it.  So S is described by its radial function rho(psi) = max_phi rho_phi(psi), where
# rho_phi is the radial function of the convex C_phi.  C_phi is the convex hull of the four
# copies of R(phi) E shifted to the rectangle's corners; its boundary consists of arcs of those
# copies and four axis-parallel segments, so rho_phi has a closed form (largest ray hit over
# the eight pieces).  The maximum over phi is found by branch and bound with the rigorous bound
#     rho_phi'(psi) <= (1 + |a - b| |phi' - phi| / r0) rho_phi(psi),   r0 = min(a, b) + min(h, k),
# which holds because rotating E by delta moves the boundary point of parameter p onto the
# unrotated boundary point of parameter p + delta up to |a - b| |sin delta|, so C_phi' is inside
# C_phi (+) disk(eps), eps = |a - b| |phi' - phi|, and the disk(eps) is inside (eps / r0) C_phi
# (C_phi contains the disk of radius r0).  For a circle the bound is exact: rotation is moot.


def _check_positive_axes(a, b):
    if a <= 0 or b <= 0:
        raise ValueError(f"the exact uncertain set needs a > 0 and b > 0 (got a={a}, b={b})")


def _scalar_params(a, b, theta, h, k, theta_bound, *, array_theta=False):
    vals = check_box_params(a, b, theta, h, k, theta_bound)
    for name, v in zip(("a", "b", "theta", "h", "k", "theta_bound"), vals, strict=True):
        if v.ndim != 0 and not (array_theta and name == "theta"):
            raise ValueError(f"{name} must be a scalar for the exact uncertain set")
    a, b, _, h, k, theta_bound = (float(v) for v in (vals[0], vals[1], 0.0, *vals[3:]))
    theta = vals[2] if array_theta else float(vals[2])
    _check_positive_axes(a, b)
    # Rotating an ellipse by pi gives the same ellipse, so bounds past pi/2 add nothing.
    return a, b, theta, h, k, min(theta_bound, HALF_PI)


def _rho_phi(psi, phi, a, b, h, k):
    """Radial function of C_phi = R(phi) E (+) [-h,h]x[-k,k] in direction psi (broadcast)."""
    ux, uy = np.cos(psi), np.sin(psi)
    c, s = np.cos(phi), np.sin(phi)
    # Direction in the ellipse frame, scaled by the semi-axes.
    ex = (c * ux + s * uy) / a
    ey = (-s * ux + c * uy) / b
    qa = ex * ex + ey * ey
    best = np.full(np.broadcast(psi, phi).shape, -np.inf)
    for sx, sy in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)):
        cx, cy = sx * h, sy * k
        fx = (c * cx + s * cy) / a
        fy = (-s * cx + c * cy) / b
        qb = ex * fx + ey * fy
        qc = fx * fx + fy * fy - 1.0
        disc = qb * qb - qa * qc
        t = (qb + np.sqrt(np.maximum(disc, 0.0))) / qa
        best = np.maximum(best, np.where(disc >= 0.0, t, -np.inf))
    # Support points of R(phi) E in the world +x and +y directions.
    ext_x = np.sqrt((a * c) ** 2 + (b * s) ** 2)
    ext_y = np.sqrt((a * s) ** 2 + (b * c) ** 2)
    off = (a * a - b * b) * s * c
    sx_y, sy_x = off / ext_y, off / ext_x  # x of the top point, y of the right point
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for sign in (1.0, -1.0):
            # Horizontal segment y = sign (k + ext_y), x in sign * x_top + [-h, h].
            t = sign * (k + ext_y) / uy
            ok = (t > 0) & (np.abs(t * ux - sign * sx_y) <= h)
            best = np.maximum(best, np.where(ok, t, -np.inf))
            # Vertical segment x = sign (h + ext_x), y in sign * y_right + [-k, k].
            t = sign * (h + ext_x) / ux
            ok = (t > 0) & (np.abs(t * uy - sign * sy_x) <= k)
            best = np.maximum(best, np.where(ok, t, -np.inf))
    return best


def _rho_max(psi, a, b, theta, h, k, tb, rtol, n0=32, threshold=None):
    """Branch and bound for max over phi in [theta - tb, theta + tb] of rho_phi(psi).

    ``theta`` is a scalar or one nominal rotation per direction.  Returns ``(low, high)``
    with ``low <= rho(psi) <= high`` and ``high <= (1 + rtol) low``.
    With ``threshold`` (membership mode), a direction stops as soon as ``low >= threshold``
    or ``high < threshold`` is known, which is far cheaper near, but not on, the boundary.
    """
    psi = np.asarray(psi, dtype=float).ravel()
    n = psi.size
    theta = np.broadcast_to(np.asarray(theta, dtype=float).ravel(), psi.shape)
    if tb == 0.0 or a == b:  # no rotation, or rotation does not change the set
        rho = _rho_phi(psi, theta, a, b, h, k)
        return rho, rho
    # rho_phi' <= (1 + |a - b| |phi' - phi| / r0) rho_phi, r0 an inradius bound of C_phi.
    slope = abs(a - b) / (min(a, b) + min(h, k))
    edges = theta[:, None] + np.linspace(-tb, tb, n0 + 1)  # (n, n0 + 1)
    rho_e = _rho_phi(psi[:, None], edges, a, b, h, k)
    low = rho_e.max(axis=1)
    width = 2.0 * tb / n0
    # Candidate intervals: owner direction, left end, right end, and the ends' values.
    own = np.repeat(np.arange(n), n0)
    left = edges[:, :-1].ravel()
    rl = rho_e[:, :-1].ravel()
    rr = rho_e[:, 1:].ravel()
    high = np.array(low)
    done = np.zeros(n, dtype=bool)
    thr = None if threshold is None else np.asarray(threshold, dtype=float).ravel()
    while True:
        eta = slope * 0.5 * width
        bound = (1.0 + eta) * np.maximum(rl, rr)
        # Max mode: an interval matters if it may beat the best value seen.  Membership
        # mode: only if it may reach the threshold.
        target = low[own] if thr is None else thr[own]
        keep = bound > target * (1.0 + 1e-15)
        if thr is not None:
            done |= low >= thr
            keep &= ~done[own]
        own, left, rl, rr, bound = own[keep], left[keep], rl[keep], rr[keep], bound[keep]
        # The set's radius is below every surviving interval's bound and the best value seen.
        high = np.array(low)
        np.maximum.at(high, own, bound)
        if own.size == 0 or eta <= rtol:
            break
        width *= 0.5
        mid = left + width
        rm = _rho_phi(psi[own], mid, a, b, h, k)
        np.maximum.at(low, own, rm)
        own = np.concatenate([own, own])
        left = np.concatenate([left, mid])
        rl, rr = np.concatenate([rl, rm]), np.concatenate([rm, rr])
    if thr is None and own.size:
        low = _polish(psi, low, own, left, rl, rr, width, a, b, theta, h, k, tb)
    return low, np.maximum(high, low)


def _polish(psi, low, own, left, rl, rr, width, a, b, theta, h, k, tb, iters=48):
    """Raise ``low`` to the local maximum around each direction's best sample.

    The bracket from the branch and bound is rigorous but only first order in the interval
    width; near a smooth maximum the best sample is within half an interval of the local
    maximiser, where ``rho_phi`` is unimodal, so a golden-section search over the two
    neighbouring intervals finds the maximum to round-off.  Only attained values are used,
    so ``low`` stays a lower bound.
    """
    best = np.maximum(rl, rr)
    order = np.lexsort((-best, own))
    first = np.unique(own[order], return_index=True)[1]
    pick = order[first]
    who = own[pick]
    centre = np.where(rl[pick] >= rr[pick], left[pick], left[pick] + width)
    lo = np.maximum(centre - width, theta[who] - tb)
    hi = np.minimum(centre + width, theta[who] + tb)
    ps = psi[who]
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = _rho_phi(ps, x1, a, b, h, k), _rho_phi(ps, x2, a, b, h, k)
    found = np.maximum(f1, f2)
    for _ in range(iters):
        right = f2 > f1
        lo = np.where(right, x1, lo)
        hi = np.where(right, hi, x2)
        x1n = np.where(right, x2, hi - g * (hi - lo))
        x2n = np.where(right, lo + g * (hi - lo), x1)
        f1n = np.where(right, f2, np.nan)
        f2n = np.where(right, np.nan, f1)
        new = np.where(right, x2n, x1n)
        fn = _rho_phi(ps, new, a, b, h, k)
        f1 = np.where(right, f1n, fn)
        f2 = np.where(right, fn, f2n)
        x1, x2 = x1n, x2n
        found = np.maximum(found, fn)
    out = np.array(low)
    np.maximum.at(out, who, found)
    return out


def uncertain_set_radius(psi, a, b, theta, h, k, theta_bound, *, rtol=1e-4):
    """Radial function of the exact uncertain set: distance from the centre to its boundary.

    Parameters
    ----------
    psi : array_like
        Directions [rad] in the world frame.
    a, b, theta, h, k, theta_bound : float
        Scalars, as for :func:`uncertain_box`, with ``a, b > 0``.
    rtol : float
        Relative width of the rigorous bracket.

    Returns
    -------
    low, high : ndarray
        Rigorous bracket ``low <= rho(psi) <= high <= (1 + rtol) low``, shaped like ``psi``.
        ``low`` is an attained radius, refined to the local maximum over the rotation by a
        golden-section search, so it is also the best estimate (typically exact to 1e-12
        relative, far inside the bracket).
    """
    a, b, theta, h, k, tb = _scalar_params(a, b, theta, h, k, theta_bound)
    psi = np.asarray(psi, dtype=float)
    low, high = _rho_max(psi, a, b, theta, h, k, tb, rtol)
    return low.reshape(psi.shape), high.reshape(psi.shape)


def in_uncertain_set(x, y, a, b, theta, h, k, theta_bound, *, rtol=1e-9):
    """Is the point inside some admissible ellipse?  Vectorized over points.

    Points are given relative to the nominal centre (world axes).  The test is exact up to a
    relative tolerance: every point of the uncertain set is reported inside, and every point
    farther out than ``rtol`` times the set's radius in its direction is reported outside.

    Parameters
    ----------
    x, y : array_like
        Point coordinates relative to the nominal centre; broadcast together.
    a, b, h, k, theta_bound : float
        Scalars, as for :func:`uncertain_box`, with ``a, b > 0``.
    theta : float or array_like
        Nominal rotation [rad], a scalar or one per point (broadcast with ``x`` and ``y``), so
        one call can test a robot's positions against an obstacle's nominal rotations over time.
    rtol : float
        Relative tolerance in radius.

    Returns
    -------
    ndarray of bool
    """
    a, b, theta, h, k, tb = _scalar_params(a, b, theta, h, k, theta_bound, array_theta=True)
    x, y = finite("x", x), finite("y", y)
    broadcast_shapes(x=x, y=y, theta=theta)
    x, y, theta = np.broadcast_arrays(x, y, theta)
    r = np.hypot(x, y).ravel()
    psi = np.arctan2(y, x).ravel()
    low, high = _rho_max(psi, a, b, theta.ravel(), h, k, tb, rtol, threshold=r)
    inside = (r <= low) | ((r <= high) & (high <= (1.0 + rtol) * low))
    return inside.reshape(x.shape)


class AreaEstimate(NamedTuple):
    """Area of the uncertain set with its error budget.

    ``lower <= true area <= upper`` holds for the rotation (phi) maximisation exactly; the
    integral over directions uses the periodic trapezoid rule, whose error is estimated by
    halving the grid (``quadrature_error``).
    """

    area: float
    lower: float
    upper: float
    quadrature_error: float


def uncertain_set_area(a, b, theta, h, k, theta_bound, *, n_psi=4096, rtol=1e-4):
    """Area of the exact uncertain set, ``(1/2) * integral of rho(psi)^2 d psi``.

    The set is centrally symmetric, so ``area = integral over [0, pi) of rho^2``, evaluated
    with the periodic trapezoid rule on ``n_psi`` directions.  Accuracy: ``lower`` and
    ``upper`` bracket the integral rigorously (relative width ``2 rtol``) as far as the
    maximisation over the rotation is concerned; ``area`` uses the refined radii (see
    :func:`uncertain_set_radius`), which agree with a run at ``rtol=1e-7`` to about 1e-10
    (tested); the quadrature error, estimated by halving the grid, is returned and is about
    3e-9 relative for the paper's Figure 1 case.

    Returns
    -------
    AreaEstimate
    """
    a, b, theta, h, k, tb = _scalar_params(a, b, theta, h, k, theta_bound)
    if int(n_psi) < 16 or int(n_psi) % 2:
        raise ValueError(f"n_psi must be an even integer >= 16 (got {n_psi!r})")
    n_psi = int(n_psi)
    psi = np.arange(n_psi) * (np.pi / n_psi)
    low, high = _rho_max(psi, a, b, theta, h, k, tb, rtol)
    step = np.pi / n_psi
    area = step * np.sum(low * low)
    coarse = 2.0 * step * np.sum(low[::2] ** 2)
    return AreaEstimate(
        area=float(area),
        lower=float(area),
        upper=float(step * np.sum(high * high)),
        quadrature_error=float(abs(area - coarse)),
    )


class Conservativeness(NamedTuple):
    """Areas of the paper's box, the world AABB and the exact uncertain set, and their ratios."""

    box_area: float
    aabb_area: float
    exact_area: float
    box_ratio: float
    aabb_ratio: float


def conservativeness(a, b, theta, h, k, theta_bound, **area_options):
    """How much the paper's box and the world AABB over-cover the exact uncertain set.

    Returns
    -------
    Conservativeness
        ``box_ratio = box area / exact area`` (>= 1), likewise ``aabb_ratio``.
    """
    a_rb, b_rb = uncertain_box(a, b, theta, h, k, theta_bound)
    hx, hy = world_aabb(a, b, theta, h, k, theta_bound)
    exact = uncertain_set_area(a, b, theta, h, k, theta_bound, **area_options).area
    box, aabb = 4.0 * a_rb * b_rb, 4.0 * hx * hy
    return Conservativeness(float(box), float(aabb), exact, float(box / exact), float(aabb / exact))


def sample_admissible(rng, size, h, k, theta_bound, *, corners=False):
    """Random admissible perturbations ``(x_U, y_U, theta_U)``, each an array of ``size``.

    Uniform in the box ``[-h, h] x [-k, k] x [-theta_bound, theta_bound]``; with
    ``corners=True`` only its eight corners (the extremes), each with probability 1/8.
    """
    rng = np.random.default_rng(rng)
    h, k, tb = nonneg("h", h), nonneg("k", k), nonneg("theta_bound", theta_bound)
    shape = (3,) + tuple(np.atleast_1d(size))
    u = rng.choice([-1.0, 1.0], size=shape) if corners else rng.uniform(-1.0, 1.0, size=shape)
    return u[0] * h, u[1] * k, u[2] * tb


def ellipse_points(a, b, theta, xc=0.0, yc=0.0, n=200):
    """Boundary points of an ellipse, shape ``(..., n, 2)``; parameters broadcast.

    Uses the paper's parametrisation (§3.1) with ``p`` in ``[-pi, pi)``.
    """
    p = np.linspace(-np.pi, np.pi, n, endpoint=False)
    a, b, theta, xc, yc = (np.asarray(v, dtype=float)[..., None] for v in (a, b, theta, xc, yc))
    c, s = np.cos(theta), np.sin(theta)
    x = xc + a * np.cos(p) * c - b * np.sin(p) * s
    y = yc + b * np.sin(p) * c + a * np.cos(p) * s
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


def _sd_first_quadrant(y0, y1, e0, e1, iterations=64):
    """Distance from (y0, y1) >= 0 to the ellipse with semi-axes e0 >= e1 > 0 (Eberly).

    D. Eberly, "Distance from a Point to an Ellipse, an Ellipsoid, or a Hyperellipsoid"
    (Geometric Tools, 2013): with ``z = (y0/e0, y1/e1)`` and ``r0 = (e0/e1)^2`` the closest
    point is ``(r0 y0 / (t - 1 + r0), y1 / t)`` where ``t`` (Eberly's ``s + 1``) is the root
    of the convex, decreasing ``G(t) = (r0 z0 / (t - 1 + r0))^2 + (z1 / t)^2 - 1`` in his
    bracket ``[z1, t_hi]``.  Eberly bisects; here each step takes the better of a Newton step
    from the bracket's left end (which stays left of the root, by convexity) and a bisection
    of the bracket in log scale (robust when ``z1`` is tiny and the root sits near the pole
    ``t = 0``); a point stops once ``|G|`` or its bracket is at round-off.  Working
    in ``t`` rather than ``s``, and with ``r0 - 1 = (e0 - e1)(e0 + e1) / e1^2``, avoids the
    cancellations in ``s + 1`` and ``t - 1 + r0`` (near-circles, points near the centre).
    ``y1 = 0`` and ``y0 = 0`` are his closed-form cases.
    """
    z0, z1 = y0 / e0, y1 / e1
    g = z0 * z0 + z1 * z1 - 1.0
    r0 = (e0 / e1) ** 2
    rm1 = (e0 - e1) * (e0 + e1) / (e1 * e1)  # r0 - 1 without cancellation
    n0 = r0 * z0
    lo = np.array(z1, dtype=float)
    hi = np.where(g < 0, 1.0, np.hypot(n0, z1))
    general = (y0 > 0) & (y1 > 0) & (g != 0)
    lo, hi = np.where(general, lo, 0.5), np.where(general, hi, 1.0)  # dummies elsewhere
    n0g, z1g = np.where(general, n0, 0.0), np.where(general, z1, 1.0)

    def G(t, n0_, z1_, rm1_):
        q0, q1 = n0_ / (t + rm1_), z1_ / t
        return q0 * q0 + q1 * q1 - 1.0, q0, q1

    rm1 = np.broadcast_to(rm1, lo.shape)
    lo, hi = lo.ravel().copy(), hi.ravel().copy()
    best, best_g = lo.copy(), np.full(lo.shape, np.inf)  # trial point with the smallest |G|
    n0f, z1f, rm1f = n0g.ravel(), z1g.ravel(), rm1.ravel()
    act = np.flatnonzero(general.ravel())  # only points still converging are iterated
    for _ in range(iterations):
        if act.size == 0:
            break
        tl, th, n0a, z1a, ra = lo[act], hi[act], n0f[act], z1f[act], rm1f[act]
        gl, q0, q1 = G(tl, n0a, z1a, ra)
        dg = -2.0 * (q0 * q0 / (tl + ra) + q1 * q1 / tl)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            newton = np.minimum(np.nan_to_num(tl - gl / dg, nan=0.0), th)
        mid = np.sqrt(tl * th)
        g_new = G(newton, n0a, z1a, ra)[0]
        g_mid = G(mid, n0a, z1a, ra)[0]
        # Keep the tightest bracket the two trial points give, and the best point seen.
        tl2 = np.maximum(tl, np.maximum(np.where(g_new >= 0, newton, tl),
                                        np.where(g_mid >= 0, mid, tl)))
        th2 = np.minimum(th, np.minimum(np.where(g_new < 0, newton, th),
                                        np.where(g_mid < 0, mid, th)))
        bg = best_g[act]
        cand = np.where(np.abs(g_new) <= np.abs(g_mid), newton, mid)
        cand_g = np.minimum(np.abs(g_new), np.abs(g_mid))
        better = cand_g < bg
        best[act] = np.where(better, cand, best[act])
        best_g[act] = np.where(better, cand_g, bg)
        lo[act], hi[act] = tl2, th2
        # Done when G is at round-off, the bracket is, or nothing moves any more.
        moving = (tl2 > tl) | (th2 < th)
        act = act[(best_g[act] > 4e-16) & (th2 - tl2 > 4e-16 * th2) & moving]
    lo = np.where(np.isfinite(best_g), best, lo).reshape(general.shape)
    t = lo
    x0 = r0 * y0 / (t + rm1)
    x1 = y1 / t
    d_general = np.hypot(x0 - y0, x1 - y1)
    # y1 == 0: closest point on the x-axis side (Eberly's numer0 / denom0 case).
    numer0, denom0 = e0 * y0, e0 * e0 - e1 * e1
    near_axis = numer0 < denom0
    xde0 = np.where(near_axis, numer0 / np.where(denom0 > 0, denom0, 1.0), 1.0)
    d_axis = np.where(near_axis,
                      np.hypot(e0 * xde0 - y0, e1 * np.sqrt(np.maximum(1.0 - xde0 * xde0, 0.0))),
                      np.abs(y0 - e0))
    d = np.where(y1 > 0, np.where(y0 > 0, d_general, np.abs(y1 - e1)), d_axis)
    return np.where(g == 0.0, 0.0, d), g


def ellipse_signed_distance(px, py, a, b, theta=0.0, xc=0.0, yc=0.0):
    """Exact signed distance from points to an ellipse: positive inside, negative outside.

    Vectorized over everything (all arguments broadcast), robust near the axes, for circles
    (``a == b``) and for points at the centre (whose distance is ``min(a, b)``).  Used for
    the true obstacles of the robustness study (paper §4.1, Figure 3).

    Parameters
    ----------
    px, py : array_like
        Points [length].
    a, b : array_like
        Semi-axes, > 0 (``a`` along the ellipse's own x-axis).
    theta : array_like
        Rotation [rad].
    xc, yc : array_like
        Centre [length].

    Returns
    -------
    ndarray
        Signed distance [length].
    """
    px, py = real_array("px", px), real_array("py", py)
    a, b = nonneg("a", a), nonneg("b", b)
    theta, xc, yc = real_array("theta", theta), real_array("xc", xc), real_array("yc", yc)
    broadcast_shapes(px=px, py=py, a=a, b=b, theta=theta, xc=xc, yc=yc)
    if (a == 0).any() or (b == 0).any():
        raise ValueError("ellipse_signed_distance needs a > 0 and b > 0")
    u, v = (np.abs(w) for w in body_frame(px - xc, py - yc, np.cos(theta), np.sin(theta)))
    swap = b > a  # work with e0 >= e1 by exchanging the axes
    e0, e1 = np.maximum(a, b), np.minimum(a, b)
    y0, y1 = np.where(swap, v, u), np.where(swap, u, v)
    d, g = _sd_first_quadrant(y0, y1, e0, e1)
    return _scalar(np.where(g < 0, d, -d))
