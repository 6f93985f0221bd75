"""Notebook 02's studies of the paper's box (§3.1): a Monte Carlo against random admissible
ellipses, tightness, and over-coverage of the exact uncertain set.

* :func:`box_monte_carlo` samples admissible ellipses and checks that the box contains them.
* :func:`box_study` runs that check and the conservativeness of one configuration.
* :func:`conservativeness_over_time` gives box / exact and AABB / exact area ratios of one
  obstacle along its nominal trajectory (paper §4.1 obstacles).

Units: lengths in the caller's unit, angles [rad], times [s].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..checks import nonneg
from ..geometry import (
    Conservativeness,
    conservativeness,
    sample_admissible,
    uncertain_box,
    world_aabb,
)

__all__ = [
    "BoxCheck",
    "BoxStudy",
    "ConservativenessSeries",
    "box_monte_carlo",
    "box_study",
    "conservativeness_from_areas",
    "conservativeness_over_time",
]


class BoxCheck(NamedTuple):
    """Result of :func:`box_monte_carlo`.

    ``violations`` counts sampled ellipses with a boundary point (or support value) outside
    the box beyond ``1e-12`` relative; ``u_ratio``/``v_ratio`` are the largest observed extent
    along the box's axes divided by ``a_rb``/``b_rb`` (tight box: -> 1), and ``worst_u``/
    ``worst_v`` the perturbations ``(x_U, y_U, theta_U)`` that attained them.
    """

    n: int
    a_rb: float
    b_rb: float
    violations: int
    u_ratio: float
    v_ratio: float
    worst_u: tuple[float, float, float]
    worst_v: tuple[float, float, float]


def _ratio(extent, half):
    if half > 0:
        return extent / half
    return 1.0 if extent <= 0 else np.inf


def box_monte_carlo(a, b, theta, h, k, theta_bound, *, n=100_000, rng=None,
                    corner_fraction=0.0, n_points=64, chunk=10_000, box=None):
    """Check the box against ``n`` random admissible ellipses.

    Each ellipse is tested twice, independently of the paper's derivation: its ``n_points``
    boundary points (paper §3.1 parametrisation) must lie in the box, and its exact extents
    along the box axes (the ellipse's support function ``sqrt(a^2 (n.e1)^2 + b^2 (n.e2)^2)``
    plus the centre offset) must not exceed the half-widths.

    Parameters
    ----------
    a, b, theta, h, k, theta_bound : float
        As for :func:`~ellipse_planner.uncertain_box` [length, rad].
    n : int
        Number of random admissible ellipses.
    rng : int or numpy.random.Generator, optional
    corner_fraction : float
        Fraction of samples with the centre offset at a corner of the h-by-k rectangle (where
        the extremes are), the rest uniform in the rectangle; ``theta_U`` is always uniform.
    n_points : int
        Boundary points per ellipse.
    chunk : int
        Ellipses per vectorized batch (bounds memory to about ``chunk * n_points * 32`` bytes).
    box : (float, float), optional
        Half-widths ``(half_u, half_v)`` of another box aligned with ``theta`` to test instead
        of :func:`~ellipse_planner.uncertain_box` (e.g. the paper's formula read literally
        past pi/2).  The same ``rng`` gives the same ellipses whatever the box.

    Returns
    -------
    BoxCheck
    """
    if int(n) < 1:
        raise ValueError(f"n must be >= 1 (got {n!r})")
    if not 0.0 <= corner_fraction <= 1.0:
        raise ValueError(f"corner_fraction must be in [0, 1] (got {corner_fraction!r})")
    a, b, h, k, tb = (float(nonneg(nm, v)) for nm, v in
                      zip("a b h k theta_bound".split(), (a, b, h, k, theta_bound), strict=True))
    theta = float(theta)
    rng = np.random.default_rng(rng)
    if box is None:
        box = uncertain_box(a, b, theta, h, k, tb)
    a_rb, b_rb = (float(nonneg(nm, v)) for nm, v in zip(("box[0]", "box[1]"), box, strict=True))
    c, s = np.cos(theta), np.sin(theta)
    p = np.linspace(-np.pi, np.pi, int(n_points), endpoint=False)
    violations, best_u, best_v = 0, -1.0, -1.0
    worst_u = worst_v = (0.0, 0.0, 0.0)
    done = 0
    while done < n:
        m = min(int(chunk), int(n) - done)
        xu, yu, tu = sample_admissible(rng, m, h, k, tb)
        n_corner = int(round(corner_fraction * m))
        if n_corner:
            sx, sy, _ = sample_admissible(rng, n_corner, h, k, tb, corners=True)
            xu[:n_corner], yu[:n_corner] = sx, sy
        phi = theta + tu
        cp, sp = np.cos(phi)[:, None], np.sin(phi)[:, None]
        ex = xu[:, None] + a * np.cos(p) * cp - b * np.sin(p) * sp
        ey = yu[:, None] + b * np.sin(p) * cp + a * np.cos(p) * sp
        u = np.abs(ex * c + ey * s).max(axis=1)
        v = np.abs(-ex * s + ey * c).max(axis=1)
        # Support function of the rotated ellipse along the box axes, plus the offset.
        off_u, off_v = xu * c + yu * s, -xu * s + yu * c
        dt = tu  # rotation of the ellipse relative to the box
        su = np.abs(off_u) + np.hypot(a * np.cos(dt), b * np.sin(dt))
        sv = np.abs(off_v) + np.hypot(a * np.sin(dt), b * np.cos(dt))
        tol = 1e-12 * max(a_rb, b_rb, 1.0)
        bad = (u > a_rb + tol) | (v > b_rb + tol) | (su > a_rb + tol) | (sv > b_rb + tol)
        violations += int(bad.sum())
        iu, iv = int(np.argmax(su)), int(np.argmax(sv))
        if su[iu] > best_u:
            best_u, worst_u = float(su[iu]), (float(xu[iu]), float(yu[iu]), float(tu[iu]))
        if sv[iv] > best_v:
            best_v, worst_v = float(sv[iv]), (float(xu[iv]), float(yu[iv]), float(tu[iv]))
        done += m
    return BoxCheck(
        n=int(n), a_rb=a_rb, b_rb=b_rb, violations=violations,
        u_ratio=_ratio(best_u, a_rb),
        v_ratio=_ratio(best_v, b_rb),
        worst_u=worst_u, worst_v=worst_v,
    )



class BoxStudy(NamedTuple):
    """One configuration of :func:`box_study`: its parameters, Monte Carlo check and areas."""

    name: str
    a: float
    b: float
    theta: float
    h: float
    k: float
    theta_bound: float
    seed: int
    check: BoxCheck
    cons: Conservativeness


def box_study(name, a, b, theta, h, k, theta_bound, *, n=100_000, seed=0, corner_fraction=0.5,
              n_psi=1024, rtol=1e-4):
    """Monte Carlo containment/tightness check and conservativeness of one configuration.

    ``n_psi``/``rtol`` go to the exact-area computation (the defaults give the area ratios to
    about 1e-4 relative in ~30 ms).
    """
    check = box_monte_carlo(a, b, theta, h, k, theta_bound, n=n, rng=seed,
                            corner_fraction=corner_fraction)
    cons = conservativeness(a, b, theta, h, k, theta_bound, n_psi=n_psi, rtol=rtol)
    return BoxStudy(str(name), float(a), float(b), float(theta), float(h), float(k),
                    float(theta_bound), int(seed), check, cons)


class ConservativenessSeries(NamedTuple):
    """Areas and ratios of one obstacle at times ``t`` (arrays shaped like ``t``)."""

    t: np.ndarray
    box_area: np.ndarray
    aabb_area: np.ndarray
    exact_area: np.ndarray
    box_ratio: np.ndarray
    aabb_ratio: np.ndarray


def conservativeness_over_time(obstacle, t, *, n_psi=1024, rtol=1e-4):
    """Box / exact and world-AABB / exact area ratios of an obstacle along its trajectory.

    Only the nominal rotation changes the ratios (size and uncertainty are fixed, the centre
    does not matter).  The exact area is a scalar computation, so this loops over ``t``;
    about 30 ms per sample with the defaults.

    Returns
    -------
    ConservativenessSeries
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    _, _, theta = obstacle.nominal(t)
    h, k, tb = (v.ravel() for v in obstacle.bounds(t))  # the uncertainty at each time
    rows = np.array([
        conservativeness(obstacle.a, obstacle.b, th, h[i], k[i], tb[i], n_psi=n_psi,
                         rtol=rtol)
        for i, th in enumerate(theta.ravel())
    ]).reshape(t.shape + (5,))
    return ConservativenessSeries(t, *np.moveaxis(rows, -1, 0))


def conservativeness_from_areas(obstacle, t, exact_area):
    """:func:`conservativeness_over_time` with the exact areas given [length^2], one per time
    of ``t`` [s]: the committed ones of ``benchmarks/bench_beyond_box.py``
    (:func:`~ellipse_planner.studies.beyond_the_box.beyond_box_results`, 141 times), so that
    notebook 02 need not compute them again.  The box and the world AABB are closed forms.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    exact = np.asarray(exact_area, dtype=float)
    if exact.shape != t.shape:
        raise ValueError(f"exact_area must have one area per time: shape {t.shape} "
                         f"(got {exact.shape})")
    if not np.all(exact > 0):
        raise ValueError("exact_area must be positive")
    _, _, theta = obstacle.nominal(t)
    h, k, tb = (np.broadcast_to(v, t.shape) for v in obstacle.bounds(t))
    a, b = obstacle.a, obstacle.b
    box, aabb = np.empty(t.shape), np.empty(t.shape)
    # scalar calls, as conservativeness() makes them: the same bits (numpy's SIMD sin and cos
    # on arrays may differ from the scalar ones in the last place); 141 times cost nothing
    for i in np.ndindex(t.shape):
        a_rb, b_rb = uncertain_box(a, b, float(theta[i]), float(h[i]), float(k[i]), float(tb[i]))
        hx, hy = world_aabb(a, b, float(theta[i]), float(h[i]), float(k[i]), float(tb[i]))
        box[i], aabb[i] = 4.0 * a_rb * b_rb, 4.0 * hx * hy
    return ConservativenessSeries(t, box, aabb, exact, box / exact, aabb / exact)
