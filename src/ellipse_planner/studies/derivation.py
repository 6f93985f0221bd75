"""Independent checks of the paper's §3.1 bounding box, used by ``notebooks/01_derivation_check``.

Nothing here is needed to plan a path; these functions exist to test :func:`uncertain_box`
against things that do not share its derivation:

paper_box
    The paper's closed form exactly as printed (its ``Gamma`` set and its ``max{a, ...}``
    rotation term), evaluated for any ``theta_bound``, including the ``Theta >= pi/2`` range the
    paper does not cover, so the notebook can show where it stops being right.
box_frame_point
    A boundary point of an admissible ellipse in the box frame, straight from the paper's
    parametrisation (no simplification).
touching_perturbation
    An admissible ellipse and boundary point that reach each side of the box (tightness).
brute_force_box
    Maximises the box-frame coordinates over a grid of ``(p, theta_U)`` and the corners of the
    centre rectangle, then zooms in; it knows nothing of the closed form.

Angles in [rad]; every function broadcasts over its array arguments.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..checks import check_box_params
from ..geometry import HALF_PI

__all__ = ["BruteForceBox", "box_frame_point", "brute_force_box", "paper_box",
           "touching_perturbation"]


def paper_box(a, b, theta, h, k, theta_bound):
    """The paper's (§3.1) ``a_RB``, ``b_RB`` formulas as printed.

    ``a_RB = d_hk max|cos(Gamma - theta_N)| + max{a, sqrt(a^2 cos^2 Theta + b^2 sin^2 Theta)}``
    and ``b_RB = d_hk max|sin(Gamma - theta_N)| + max{b, sqrt(a^2 sin^2 Theta + b^2 cos^2
    Theta)}`` with ``Gamma = {atan(k/h), atan(-k/h)}``.  The paper states them for
    ``Theta < pi/2`` only; here they are evaluated for every ``theta_bound`` on purpose.
    ``Gamma`` uses ``arctan2(+-k, h)``, which equals ``atan(+-k/h)`` for ``h > 0`` and is its
    limit at ``h = 0``, where the paper's expression is undefined.

    Returns
    -------
    a_rb, b_rb : ndarray or float
    """
    a, b, theta, h, k, tb = check_box_params(a, b, theta, h, k, theta_bound)
    d_hk = np.hypot(h, k)
    gamma = np.stack(np.broadcast_arrays(np.arctan2(k, h), np.arctan2(-k, h)))
    a_rb = d_hk * np.abs(np.cos(gamma - theta)).max(axis=0) + np.maximum(
        a, np.sqrt((a * np.cos(tb)) ** 2 + (b * np.sin(tb)) ** 2))
    b_rb = d_hk * np.abs(np.sin(gamma - theta)).max(axis=0) + np.maximum(
        b, np.sqrt((a * np.sin(tb)) ** 2 + (b * np.cos(tb)) ** 2))
    return a_rb[()], b_rb[()]


def box_frame_point(p, x_u, y_u, theta_u, a, b, theta):
    """Coordinates ``(x_eR, y_eR)`` of an admissible ellipse's boundary point in the box frame.

    The paper's parametrisation (§3.1): ``x_e = x_U + a cos p cos phi - b sin p sin phi``,
    ``y_e = y_U + b sin p cos phi + a cos p sin phi`` with ``phi = theta + theta_U``, then the
    rotation by ``-theta`` into the frame of the nominal ellipse.  All arguments broadcast.
    """
    phi = theta + theta_u
    cp, sp = np.cos(p), np.sin(p)
    cf, sf = np.cos(phi), np.sin(phi)
    x_e = x_u + a * cp * cf - b * sp * sf
    y_e = y_u + b * sp * cf + a * cp * sf
    c, s = np.cos(theta), np.sin(theta)
    return x_e * c + y_e * s, -x_e * s + y_e * c


def touching_perturbation(a, b, theta, h, k, theta_bound):
    """Admissible ``(x_U, y_U, theta_U, p)`` whose boundary point reaches the box's sides.

    Built from the maximisers of the separated terms (notebook 01, steps 2-6): the corner of
    the centre rectangle that maximises the linear term, a rotation offset in
    ``{0, min(theta_bound, pi/2)}`` (the candidates for ``max sqrt(a^2 cos^2 + b^2 sin^2)``),
    and ``p = atan2(B, A)`` for the sinusoid ``A cos p + B sin p`` that remains.

    Returns
    -------
    x_side, y_side : tuple of 4 ndarrays
        ``(x_U, y_U, theta_U, p)`` with ``x_eR = a_rb`` (resp. ``y_eR = b_rb``) there.
    """
    a, b, theta, h, k, tb = np.broadcast_arrays(*check_box_params(a, b, theta, h, k, theta_bound))
    c, s = np.cos(theta), np.sin(theta)
    cand = np.stack([np.zeros_like(tb), np.minimum(tb, HALF_PI)])
    # x side: f_X1 = x_U c + y_U s, and x_eR - f_X1 = a cos(tU) cos p - b sin(tU) sin p.
    gx = (a * np.cos(cand)) ** 2 + (b * np.sin(cand)) ** 2
    tu_x = np.take_along_axis(cand, gx.argmax(axis=0)[None], axis=0)[0]
    x_side = (h * np.sign(c), k * np.sign(s), tu_x,
              np.arctan2(-b * np.sin(tu_x), a * np.cos(tu_x)))
    # y side: f_Y1 = -x_U s + y_U c, and y_eR - f_Y1 = a sin(tU) cos p + b cos(tU) sin p.
    gy = (a * np.sin(cand)) ** 2 + (b * np.cos(cand)) ** 2
    tu_y = np.take_along_axis(cand, gy.argmax(axis=0)[None], axis=0)[0]
    y_side = (-h * np.sign(s), k * np.sign(c), tu_y,
              np.arctan2(b * np.cos(tu_y), a * np.sin(tu_y)))
    return x_side, y_side


class BruteForceBox(NamedTuple):
    """Result of :func:`brute_force_box`: refined maxima and the coarse grid's maxima."""

    a_rb: np.ndarray
    b_rb: np.ndarray
    a_rb_grid: np.ndarray
    b_rb_grid: np.ndarray


def _zoom(comp, t0, p0, wt, wp, tb, args, m, n_zoom):
    """Refine maxima of one box-frame coordinate from the starts ``(t0, p0)`` (pattern search).

    Each step evaluates an ``m x m`` grid of half-widths ``(wt, wp)`` centred on the best point
    so far (``theta_U`` clipped to ``[-tb, tb]``).  A width is halved unless the best point lies
    on that edge of the window (then the window moves instead, so a long flat ridge is
    followed to its end); the ends ``+-tb`` are the domain's edge, not the window's.  The
    centre is on the grid, so the value never decreases.
    """
    lin = np.linspace(-1.0, 1.0, m)
    for _ in range(n_zoom):
        tg = np.clip(t0[:, :, None] + wt[:, :, None] * lin, -tb[:, :, None], tb[:, :, None])
        pg = p0[:, :, None] + wp[:, :, None] * lin
        vals = box_frame_point(pg[..., None, :], *args[:2], tg[..., :, None],
                               *args[2:])[comp]
        flat = vals.reshape(vals.shape[:2] + (-1,))
        best = flat.argmax(axis=-1)
        it, ip = np.divmod(best, m)
        t0 = np.take_along_axis(tg, it[..., None], axis=-1)[..., 0]
        p0 = np.take_along_axis(pg, ip[..., None], axis=-1)[..., 0]
        edge_t = ((it == 0) | (it == m - 1)) & (np.abs(t0) < tb)
        edge_p = (ip == 0) | (ip == m - 1)
        wt = np.where(edge_t, wt, 0.5 * wt)
        wp = np.where(edge_p, wp, 0.5 * wp)
    return np.take_along_axis(flat, best[..., None], axis=-1)[..., 0]


def brute_force_box(a, b, theta, h, k, theta_bound, *, n_p=256, n_t=129, n_slabs=8,
                    n_zoom=40, m=9, chunk=16):
    """Box half-widths by direct maximisation of ``x_eR`` and ``y_eR`` (no closed form).

    ``x_eR`` is linear in the centre offset, so its maximum over the rectangle is at one of the
    four corners; over ``(p, theta_U)`` it is searched on an ``n_p x n_t`` grid (``p`` in
    ``[-pi, pi)``, ``theta_U`` in ``[-theta_bound, theta_bound]``), then refined by a pattern
    search (:func:`_zoom`) from the best grid point of each corner in each of ``n_slabs`` slabs
    of ``theta_U`` (several starts, so a second local maximum is not missed).  Every value is
    attained by an admissible ellipse, so the result is a lower bound on the true half-width.

    Parameters
    ----------
    a, b, theta, h, k, theta_bound : array_like
        As for :func:`~ellipse_planner.uncertain_box`; broadcast to a 1-D batch of cases.
    n_p, n_t, n_slabs, n_zoom, m, chunk : int
        Grid sizes, number of starts per corner, refinement steps, refinement grid size, and
        cases per vectorized batch (memory is about ``chunk * 4 * n_t * n_p * 48`` bytes).

    Returns
    -------
    BruteForceBox
    """
    vals = check_box_params(a, b, theta, h, k, theta_bound)
    a, b, theta, h, k, tb = (np.ravel(v) for v in np.broadcast_arrays(*vals))
    n = a.size
    sx = np.array([1.0, 1.0, -1.0, -1.0])
    sy = np.array([1.0, -1.0, 1.0, -1.0])
    pgrid = np.linspace(-np.pi, np.pi, n_p, endpoint=False)
    sgrid = np.linspace(-1.0, 1.0, n_t)
    slabs = np.array_split(np.arange(n_t), n_slabs)
    grid_max = np.empty((2, n))
    starts_t = np.empty((2, n, 4 * n_slabs))
    starts_p = np.empty((2, n, 4 * n_slabs))
    for lo in range(0, n, chunk):
        sl = slice(lo, lo + chunk)
        # Axes (case, corner, theta_U, p).
        ca, cb, cth, ch, ck, ctb = (v[sl, None, None, None] for v in (a, b, theta, h, k, tb))
        xy = box_frame_point(pgrid, ch * sx[:, None, None], ck * sy[:, None, None],
                             sgrid[:, None] * ctb, ca, cb, cth)
        for comp, v in enumerate(xy):
            grid_max[comp, sl] = v.max(axis=(1, 2, 3))
            for j, rows in enumerate(slabs):
                block = v[:, :, rows, :].reshape(v.shape[0], 4, -1)
                it, ip = np.divmod(block.argmax(axis=-1), n_p)
                cols = slice(4 * j, 4 * j + 4)
                starts_t[comp, sl, cols] = sgrid[rows][it] * tb[sl, None]
                starts_p[comp, sl, cols] = pgrid[ip]
    # Starts are ordered (slab, corner); broadcast each case's parameters to its 4 * n_slabs.
    rep = lambda v: np.broadcast_to(v[:, None], (n, 4 * n_slabs))  # noqa: E731
    x_u = rep(h) * np.tile(sx, n_slabs)
    y_u = rep(k) * np.tile(sy, n_slabs)
    wt = rep(tb) * (2.0 / (n_t - 1))
    wp = np.full((n, 4 * n_slabs), 2.0 * (2.0 * np.pi / n_p))
    args = [a_[..., None, None] for a_ in (x_u, y_u, rep(a), rep(b), rep(theta))]
    refined = [
        _zoom(comp, starts_t[comp], starts_p[comp], wt, wp, rep(tb), args, m, n_zoom).max(axis=1)
        for comp in (0, 1)
    ]
    return BruteForceBox(
        a_rb=np.maximum(refined[0], grid_max[0]),
        b_rb=np.maximum(refined[1], grid_max[1]),
        a_rb_grid=grid_max[0],
        b_rb_grid=grid_max[1],
    )
