"""A seeded gallery of scenarios: the paper's, crossing traffic, a crowd, a narrow gap.

Every entry is a function of its arguments alone: the same ``name``, ``n_obstacles``, ``rng``
(an integer seed) and uncertainty give the same scenario, obstacle for obstacle, on any
machine.  All entries share the paper's planning problem (unit square, start (0, 0), goal
(1, 1), horizon 10 s), so the paper's path family and every planner option apply unchanged.

``"paper"``
    The paper's five ellipses (:func:`~ellipse_planner.scenario.paper_scenario`); always 5
    obstacles, ``rng`` is not used.
``"crossing"``
    Crossing traffic (default 8 vehicles): elongated ellipses in straight lanes across the
    robot's diagonal, half moving along x (eastbound or westbound; the first half, and the
    odd one out), half along y (northbound or southbound), each at
    its own constant speed (0.08 to 0.2 length/s) with its long axis along its motion.  The
    lanes lie between 0.2 and 0.8, so the traffic crosses the middle of the square.
    Trajectories are recorded samples (:class:`~ellipse_planner.scenario.Table`, two per
    obstacle: straight lines at constant speed over [0, horizon]).
``"crowd"``
    Many small ellipses (default 20, semi-axes 0.005 to 0.02) scattered uniformly over the
    square, each wobbling about its place (amplitude up to 0.03, 0.5 to 2 rad/s) and
    turning (up to 0.5 rad).  The generator of the scaling benchmark
    (``benchmarks/bench_scaling.py``).
``"narrow-gap"``
    Two walls of ellipses across the square (default 12, half each) at ``x = 1/3`` and
    ``x = 2/3``, each with one gap (0.16 wide between the nominal tips) at a random height
    between 0.3 and 0.7; each wall sways along x and its gap moves up and down, the wall as
    one body.

Random entries draw from ``numpy.random.default_rng(rng)`` only, and every obstacle is
placed so that its boxes (with the requested uncertainty) stay at least
:data:`START_GOAL_CLEARANCE` from the start and the goal at every time: random placements
that would come closer are drawn again, and a structured layout (the walls) that cannot
keep that distance is a ``ValueError``.  For the random entries the bound is conservative:
a box lies within ``sqrt(2) (max(a, b) + hypot(h, k))`` of its obstacle's nominal centre; the
walls' boxes are world-aligned, and their sweep is bounded exactly.

Default uncertainty, per entry, when ``h``, ``k`` or ``theta_bound`` is ``None``: the
paper's and crossing traffic ``h = k = 0.02``, ``theta_bound = 10 deg`` (the workbook's
default for the paper); the narrow gap 0.01, 0.01, 10 deg; the crowd, whose ellipses are
smaller, 0.005, 0.005, 10 deg.

:func:`scenario_from_spec` reads the command line's ``--scenario`` values: ``paper``,
``gallery:NAME[:N[:SEED]]`` or a TOML file.  (The gallery sits above
:mod:`ellipse_planner.scenario`, which it builds on, so
:func:`~ellipse_planner.scenario.get_scenario` itself knows only ``paper`` and files.)
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .checks import bound_number, check_count, clip, register
from .geometry import uncertain_box
from .scenario import (
    MAX_OBSTACLES,
    Obstacle,
    Scenario,
    Sinusoid,
    Table,
    get_scenario,
    paper_scenario,
)
from .uncertainty import Uncertainty

__all__ = [
    "GALLERY",
    "GalleryEntry",
    "START_GOAL_CLEARANCE",
    "gallery_scenario",
    "register_gallery_scenario",
    "scenario_from_spec",
]

#: Least distance [length] between the start or the goal and any obstacle's box, at any time.
START_GOAL_CLEARANCE = 0.05

_DEG10 = float(np.deg2rad(10.0))  # [rad]
_HORIZON = 10.0  # [s], the paper's t_expt
_MAX_DRAWS = 10_000  # random placements tried per obstacle before giving up
_BATCH = 64  # candidates drawn at a time; fixed, so a seed gives the same obstacles always


class GalleryEntry(NamedTuple):
    """One scenario of :data:`GALLERY`.

    ``build(n_obstacles, gen, h, k, theta_bound)`` returns the obstacles (a tuple), drawing
    only from the ``numpy.random.Generator`` ``gen``.
    """

    build: Callable
    summary: str
    default_n: int
    min_n: int
    max_n: int | None  # None: no upper limit
    uncertainty: tuple[float, float, float]  # default (h, k, theta_bound [rad])


def _reach(a, b, h, k):
    """Radius [length] about the nominal centre that contains the obstacle's box: each
    half-width of the box is at most ``max(a, b) + hypot(h, k)``."""
    return np.sqrt(2.0) * (np.maximum(a, b) + np.hypot(h, k))


def _point_segment_distance(p, q0, q1):
    """Distance [length] from points ``p`` to segments ``q0 q1``, all ``(..., 2)``."""
    d = q1 - q0
    L2 = np.sum(d * d, axis=-1)
    s = np.clip(np.sum((p - q0) * d, axis=-1) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.hypot(*np.moveaxis(p - (q0 + s[..., None] * d), -1, 0))


def _ends():
    return np.array([0.0, 0.0]), np.array([1.0, 1.0])


def _paper(n, gen, h, k, theta_bound):
    return paper_scenario(h=h, k=k, theta_bound=theta_bound).obstacles


def _draw_clear(n, gen, candidates, clearance_of):
    """The first ``n`` of the candidates (drawn ``_BATCH`` at a time by
    ``candidates(gen, size)``, a dict of arrays) whose ``clearance_of(batch)`` is at least
    :data:`START_GOAL_CLEARANCE`."""
    kept = []
    drawn = 0
    while len(kept) < n:
        if drawn > _MAX_DRAWS * max(n, 1):
            raise ValueError(f"could not place {n} obstacles clear of the start and goal "
                             f"(kept {len(kept)} of {drawn} random placements): the "
                             f"uncertainty is too large for this scenario")
        batch = candidates(gen, _BATCH)
        drawn += _BATCH
        ok = np.flatnonzero(clearance_of(batch) >= START_GOAL_CLEARANCE)
        kept.extend({key: float(v[i]) for key, v in batch.items()} for i in ok)
    return kept[:n]


def _crowd(n, gen, h, k, theta_bound):
    def candidates(g, size):
        u = g.uniform  # one call per parameter, in this fixed order
        return {
            "a": u(0.005, 0.02, size), "b": u(0.005, 0.02, size),  # [length]
            "cx": u(0.0, 1.0, size), "cy": u(0.0, 1.0, size),      # [length]
            "Ax": u(0.0, 0.03, size), "wx": u(0.5, 2.0, size), "px": u(0.0, 2 * np.pi, size),
            "Ay": u(0.0, 0.03, size), "wy": u(0.5, 2.0, size), "py": u(0.0, 2 * np.pi, size),
            "th0": u(0.0, np.pi, size),                             # [rad]
            "At": u(0.0, 0.5, size), "wt": u(0.5, 2.0, size), "pt": u(0.0, 2 * np.pi, size),
        }

    def clearance(c):
        centre = np.stack([c["cx"], c["cy"]], axis=-1)
        # A sum of sinusoids stays within sum |A| of its constant along each axis.
        wobble = np.hypot(c["Ax"], c["Ay"]) + _reach(c["a"], c["b"], h, k)
        return np.min([np.hypot(*(centre - p).T) for p in _ends()], axis=0) - wobble

    return tuple(
        Obstacle(f"C{i + 1}", c["a"], c["b"],
                 Sinusoid(c["cx"], ((c["Ax"], c["wx"], c["px"]),)),
                 Sinusoid(c["cy"], ((c["Ay"], c["wy"], c["py"]),)),
                 Sinusoid(c["th0"], ((c["At"], c["wt"], c["pt"]),)),
                 h=h, k=k, theta_bound=theta_bound)
        for i, c in enumerate(_draw_clear(n, gen, candidates, clearance)))


def _crossing(n, gen, h, k, theta_bound):
    H = _HORIZON

    def candidates(g, size, along_x):
        u = g.uniform
        lane0, lane1 = u(0.25, 0.75, size), u(-0.05, 0.05, size)  # lane [length], its drift
        speed = u(0.08, 0.2, size)  # [length/s]
        sign = np.where(u(0.0, 1.0, size) < 0.5, -1.0, 1.0)
        travel = sign * speed * H
        # Enter at a point from which the vehicle crosses some of the square in [0, H].
        s0 = np.where(sign > 0, u(0.0, 1.0, size) * (1.0 + speed * H) - speed * H,
                      u(0.0, 1.0, size) * (1.0 + speed * H))
        s1 = s0 + travel
        a, b = u(0.04, 0.07, size), u(0.02, 0.035, size)  # [length], a along the motion
        x0 = np.where(along_x, s0, lane0)
        x1 = np.where(along_x, s1, lane0 + lane1)
        y0 = np.where(along_x, lane0, s0)
        y1 = np.where(along_x, lane0 + lane1, s1)
        return {"x0": x0, "x1": x1, "y0": y0, "y1": y1, "a": a, "b": b,
                "theta": np.arctan2(y1 - y0, x1 - x0)}

    def clearance(c):
        q0 = np.stack([c["x0"], c["y0"]], axis=-1)
        q1 = np.stack([c["x1"], c["y1"]], axis=-1)
        near = np.min([_point_segment_distance(p, q0, q1) for p in _ends()], axis=0)
        return near - _reach(c["a"], c["b"], h, k)

    t = (0.0, H)
    # The first stream (along x) gets the odd vehicle out.
    streams = [_draw_clear(m, gen, lambda g, size, ax=ax: candidates(g, size, ax), clearance)
               for m, ax in ((n - n // 2, True), (n // 2, False))]
    return tuple(
        Obstacle(f"V{i + 1}", c["a"], c["b"], Table(t, (c["x0"], c["x1"])),
                 Table(t, (c["y0"], c["y1"])), Table(t, (c["theta"], c["theta"])),
                 h=h, k=k, theta_bound=theta_bound)
        for i, c in enumerate(streams[0] + streams[1]))


def _narrow_gap(n, gen, h, k, theta_bound):
    gap = 0.16  # [length] between the nominal tips on either side of the gap
    a = 0.02  # [length] the walls' half-thickness, across the wall
    obstacles = []
    for w, (x_wall, m) in enumerate(((1.0 / 3.0, n - n // 2), (2.0 / 3.0, n // 2))):
        y_gap = float(gen.uniform(0.3, 0.7))
        sway = (float(gen.uniform(0.0, 0.03)), float(gen.uniform(0.3, 1.0)),
                float(gen.uniform(0.0, 2 * np.pi)))  # (A [length], omega [rad/s], phi [rad])
        drift = (float(gen.uniform(0.0, 0.08)), float(gen.uniform(0.3, 1.0)),
                 float(gen.uniform(0.0, 2 * np.pi)))
        # Below and above the gap, from beyond the square by more than the drift, so that
        # the wall never opens at an edge; ellipses touch tip to tip.
        lo, hi = (-0.1, y_gap - gap / 2), (y_gap + gap / 2, 1.1)
        m_lo = min(max(round(m * (lo[1] - lo[0]) / (hi[1] - hi[0] + lo[1] - lo[0])), 1), m - 1)
        wall = [(y0 + (2 * j + 1) * (y1 - y0) / (2 * count), (y1 - y0) / (2 * count))
                for (y0, y1), count in ((lo, m_lo), (hi, m - m_lo)) for j in range(count)]
        for j, (yc, half) in enumerate(wall):
            obstacles.append(Obstacle(
                f"W{w + 1}.{j + 1}", a, half,
                Sinusoid(x_wall, (sway,)), Sinusoid(yc, (drift,)),
                Sinusoid(0.0), h=h, k=k, theta_bound=theta_bound))
    for o in obstacles:
        # The nominal rotation is 0, so every box is world-aligned and the boxes over time
        # sweep the box grown by the wobble amplitudes: the exact distance from a point.
        a_rb, b_rb = uncertain_box(o.a, o.b, 0.0, h, k, theta_bound)
        half = np.array([a_rb + abs(o.x.terms[0][0]), b_rb + abs(o.y.terms[0][0])])
        for p in _ends():
            gap_to = np.maximum(np.abs(p - (o.x.c0, o.y.c0)) - half, 0.0)
            if np.hypot(*gap_to) < START_GOAL_CLEARANCE:
                raise ValueError(f"narrow-gap: obstacle {o.name} comes within "
                                 f"{START_GOAL_CLEARANCE} of the start or goal with h = {h}, "
                                 f"k = {k}: the uncertainty is too large for this scenario")
    return tuple(obstacles)


#: The gallery by name; :func:`gallery_scenario` builds one, the CLI's
#: ``--scenario gallery:NAME`` reads this.
GALLERY = {
    "paper": GalleryEntry(_paper, "the paper's five moving ellipses E1..E5 (§4.1)",
                          5, 5, 5, (0.02, 0.02, _DEG10)),
    "crossing": GalleryEntry(_crossing, "crossing traffic: vehicles in straight lanes across "
                             "the diagonal, half along x, half along y", 8, 1, None,
                             (0.02, 0.02, _DEG10)),
    "crowd": GalleryEntry(_crowd, "a crowd of small wobbling ellipses scattered at random",
                          20, 1, None, (0.005, 0.005, _DEG10)),
    "narrow-gap": GalleryEntry(_narrow_gap, "two swaying walls of ellipses, each with one "
                               "moving gap", 12, 4, None, (0.01, 0.01, _DEG10)),
}


def register_gallery_scenario(name, entry):
    """Add a :class:`GalleryEntry` to :data:`GALLERY` under ``name``, which must not be taken
    (every registry of the package refuses a duplicate rather than replace it silently)."""
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"name must be a non-empty string without ':' (got {name!r})")
    if not isinstance(entry, GalleryEntry):
        raise TypeError(f"entry must be a GalleryEntry (got {type(entry).__name__})")
    return register(GALLERY, name, entry, "gallery scenario")


def _seed_generator(rng):
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, bool) or not isinstance(rng, numbers.Integral) or rng < 0:
        raise ValueError(f"rng must be an integer seed >= 0 or a numpy Generator (got {rng!r})")
    return np.random.default_rng(int(rng))


def gallery_scenario(name, *, n_obstacles=None, rng=0, h=None, k=None, theta_bound=None,
                     uncertainty=None):
    """A scenario of the gallery (:data:`GALLERY`), the same for the same arguments.

    Parameters
    ----------
    name : str
        ``"paper"``, ``"crossing"``, ``"crowd"``, ``"narrow-gap"`` or a registered name.
    n_obstacles : int, optional
        How many obstacles; default the entry's (5, 8, 20, 12).  The paper's takes only 5,
        the narrow gap at least 4 (two per wall).
    rng : int or numpy.random.Generator
        Seed of the random layout (default 0); a Generator is drawn from in place.
    h, k : float, optional
        Centre uncertainty [length] of every obstacle, >= 0; default the entry's.
    theta_bound : float, optional
        Rotation uncertainty [rad] of every obstacle, >= 0; default the entry's.
    uncertainty : Uncertainty, optional
        Instead of ``h``, ``k``, ``theta_bound``: every obstacle's model
        (:mod:`ellipse_planner.uncertainty`), e.g. bounds that grow with time.  The layout
        keeps the start and goal clear at the model's largest bounds over the horizon.

    Returns
    -------
    Scenario
        ``meta`` holds ``source`` (``"gallery:NAME"``), ``name``, ``description``,
        ``n_obstacles`` and ``seed`` (``None`` for a Generator).

    Raises
    ------
    ValueError
        For an unknown name (the message lists the gallery), an obstacle count out of range,
        a bad seed or uncertainty, or an uncertainty so large that the obstacles cannot be
        kept :data:`START_GOAL_CLEARANCE` from the start and goal.
    """
    if name not in GALLERY:
        raise ValueError(f"name must be one of {tuple(GALLERY)} (got {name!r})")
    entry = GALLERY[name]
    n = entry.default_n if n_obstacles is None else check_count("n_obstacles", n_obstacles,
                                                                entry.min_n)
    most = MAX_OBSTACLES if entry.max_n is None else min(entry.max_n, MAX_OBSTACLES)
    if n > most:
        raise ValueError(f"n_obstacles must be at most {most} for {name!r} (got {n})")
    gen = _seed_generator(rng)
    if uncertainty is not None:
        if not isinstance(uncertainty, Uncertainty):
            raise TypeError(f"uncertainty must be an Uncertainty model (got "
                            f"{type(uncertainty).__name__})")
        if any(v is not None for v in (h, k, theta_bound)):
            raise ValueError("give h, k, theta_bound or uncertainty, not both")
        h, k, theta_bound = uncertainty.max_bounds(0.0, _HORIZON)
    h, k, theta_bound = (bound_number(label, d if v is None else v) for label, v, d in
                         zip(("h", "k", "theta_bound"), (h, k, theta_bound), entry.uncertainty,
                             strict=True))
    obstacles = tuple(entry.build(n, gen, h, k, theta_bound))
    if uncertainty is not None:  # laid out for the largest bounds, planned with the model
        obstacles = tuple(replace(o, uncertainty=uncertainty) for o in obstacles)
    seed = None if isinstance(rng, np.random.Generator) else int(rng)
    return Scenario(obstacles=obstacles, meta={
        "source": f"gallery:{name}", "name": name, "description": entry.summary,
        "n_obstacles": len(obstacles), "seed": seed})


def scenario_from_spec(spec, *, h=None, k=None, theta_bound=None):
    """The scenario a ``--scenario`` value names, with every obstacle's uncertainty replaced
    where ``h``, ``k`` [length] or ``theta_bound`` [rad] is given.

    ``spec`` is ``"paper"`` (:func:`~ellipse_planner.scenario.paper_scenario`),
    ``"gallery:NAME"``, ``"gallery:NAME:N"`` or ``"gallery:NAME:N:SEED"`` (a gallery
    scenario with ``N`` obstacles and layout seed ``SEED``, default the entry's count and
    seed 0; ``N`` may be empty: ``gallery:crowd::3``), or the path of a TOML scenario file.
    For a gallery scenario the given uncertainty goes into the generator, so the layout
    keeps the start and goal clear at that uncertainty.

    Raises
    ------
    ValueError
        A malformed ``gallery:`` spec, or what :func:`gallery_scenario` and
        :func:`~ellipse_planner.scenario.get_scenario` raise (``ScenarioError`` for a file).
    """
    if isinstance(spec, str) and spec.startswith("gallery:"):
        parts = spec.split(":")[1:]
        if not 1 <= len(parts) <= 3 or parts[0] not in GALLERY:
            raise ValueError(f"scenario {clip(spec, 80)!r}: expected gallery:NAME[:N[:SEED]] "
                             f"with NAME one of {', '.join(GALLERY)}")
        numbers_ = []
        for what, text in zip(("N", "SEED"), parts[1:], strict=False):
            if text == "":
                numbers_.append(None)
                continue
            try:
                numbers_.append(int(text))
            except ValueError:
                raise ValueError(f"scenario {clip(spec, 80)!r}: {what} must be an integer "
                                 f"(got {clip(text, 80)!r})") from None
        n, seed = (numbers_ + [None, None])[:2]
        return gallery_scenario(parts[0], n_obstacles=n, rng=0 if seed is None else seed,
                                h=h, k=k, theta_bound=theta_bound)
    return get_scenario(spec, h=h, k=k, theta_bound=theta_bound)
