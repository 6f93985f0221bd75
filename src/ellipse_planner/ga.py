"""A genetic algorithm that mirrors MATLAB's ``ga`` on a bound-constrained problem.

The paper (Singh & Gopal, §4) solves its 6-variable path problem with the GA of
MATLAB's "Genetic Algorithm and Direct Search Toolbox", population 40, every other
option at its default.  :func:`minimize` reproduces that solver's documented
behaviour for a problem whose only constraints are bounds, in plain numpy, with a
scipy-style interface (``fun`` vectorized over the population, an
:class:`scipy.optimize.OptimizeResult` back).

One generation (MathWorks, "How the Genetic Algorithm Works"):

1. rank fitness scaling (``fitscalingrank``) turns the raw scores into expectations;
2. stochastic uniform selection (``selectionstochunif``) picks the parents, which are
   then shuffled;
3. the ``elite_count`` best individuals pass unchanged (their scores are reused);
4. ``round(crossover_fraction * (P - elite_count))`` children come from scattered
   crossover (``crossoverscattered``) of consecutive parent pairs;
5. the remaining children come from mutation: adaptive feasible
   (``mutationadaptfeasible``, MATLAB's default when there are bounds) or Gaussian
   (``mutationgaussian``).

The run stops on MATLAB's R2014a+ "average change" test or at ``max_generations``.

References (MathWorks documentation, Global Optimization Toolbox):

- "ga" reference page, https://www.mathworks.com/help/gads/ga.html
- "How the Genetic Algorithm Works",
  https://www.mathworks.com/help/gads/how-the-genetic-algorithm-works.html
- "Genetic Algorithm Options",
  https://www.mathworks.com/help/gads/genetic-algorithm-options.html
- "Fitness Scaling", https://www.mathworks.com/help/gads/fitness-scaling.html
- "Vary Mutation and Crossover",
  https://www.mathworks.com/help/gads/vary-mutation-and-crossover.html
- Global Optimization Toolbox release notes, R2014a (stall test changed to the
  average relative change).

Departures from MATLAB, in one place (each is repeated where it happens):

- Bounds are closed, ``low <= x <= high``, as in MATLAB's ``lb``/``ub``.  The paper's
  parameters lie in ``[0, 1)``; a caller that needs the open end passes
  ``high = np.nextafter(1, 0)``.
- ``mutation="gaussian"`` clips its children to the bounds.  MATLAB's
  ``mutationgaussian`` does no bound handling (MathWorks warns it is "only
  appropriate for unconstrained" problems); clipping keeps every individual
  feasible, which the path problem needs.
- ``mutationadaptfeasible``'s step size is state of this run, not a ``persistent``
  variable shared by every run in the session as in MATLAB.
- The adaptive-feasible directions are our own construction from the documented
  description (see :func:`_mutation_adaptfeasible`), not a copy of MATLAB's source,
  so runs match MATLAB's in distribution, not number for number.  The random
  streams differ from MATLAB's in any case.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import Bounds, OptimizeResult

__all__ = ["minimize"]

MUTATIONS = ("adaptfeasible", "gaussian")

# The adaptive-feasible step size is always 4**-k, k = 0 .. 13: it starts at 1, is
# multiplied or divided by 4, and its floor sqrt(eps) = sqrt(2**-52) = 4**-13 exactly.
# Keeping the integer k makes 1/sqrt(step) = 2**k an exact integer (the LTMADS basis
# entries below need integers).
_STEP_EXPONENT_MAX = 13

# A bound counts as active (binding) for adaptive-feasible mutation when the point is
# within this fraction of the variable's range from it: MATLAB ga's default
# ConstraintTolerance, 1e-3, made relative to the range (ours, MATLAB's is absolute).
_ACTIVE_TOL = 1e-3

# MATLAB ga's exitflag values, used as OptimizeResult.status.
_STATUS_TOLERANCE = 1
_STATUS_MAX_GENERATIONS = 0
_STATUS_CALLBACK = -1


# ----------------------------------------------------------------------------- inputs


def _integer(name, value, minimum):
    try:
        out = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer (got {value!r})") from None
    if out < minimum:
        raise ValueError(f"{name} must be >= {minimum} (got {value!r})")
    return out


def _real(name, value):
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number (got {value!r})") from None


def _parse_bounds(bounds):
    """Return ``(low, high)`` float arrays of shape ``(n,)`` from ``bounds``.

    ``bounds`` is a :class:`scipy.optimize.Bounds` with 1-D ``lb``/``ub`` or a sequence
    of ``(low, high)`` pairs, one per variable, as in scipy.
    """
    if isinstance(bounds, Bounds):
        low = np.asarray(bounds.lb, dtype=float)
        high = np.asarray(bounds.ub, dtype=float)
        if low.ndim != 1 or high.ndim != 1 or low.shape != high.shape:
            raise ValueError(
                "bounds: a scipy.optimize.Bounds needs 1-D lb and ub of one length, one "
                f"entry per variable (got lb shape {low.shape}, ub shape {high.shape})"
            )
    else:
        try:
            arr = np.asarray(bounds, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"bounds must be a sequence of (low, high) pairs (got {bounds!r})"
            ) from None
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ValueError(
                "bounds must be a sequence of (low, high) pairs, shape (n, 2) "
                f"(got shape {arr.shape})"
            )
        low, high = arr[:, 0].copy(), arr[:, 1].copy()
    if low.size == 0:
        raise ValueError("bounds must describe at least one variable (got none)")
    if not (np.isfinite(low).all() and np.isfinite(high).all()):
        raise ValueError(f"bounds must be finite (got low={low}, high={high})")
    if not (low < high).all():
        bad = np.flatnonzero(~(low < high))
        raise ValueError(
            f"bounds need low < high for every variable (fails for variables {bad.tolist()})"
        )
    return low, high


def _evaluate(fun, population):
    """``fun(population)`` as a float array of shape ``(m,)``, refusing bad shapes and NaN.

    The population is passed read-only, so a ``fun`` that would modify it in place
    fails loudly instead of corrupting the search.
    """
    population.flags.writeable = False
    scores = np.asarray(fun(population), dtype=float)
    m = population.shape[0]
    if scores.shape != (m,):
        raise ValueError(
            f"fun must return an array of shape ({m},) for a population of shape "
            f"{population.shape} (got shape {scores.shape})"
        )
    if np.isnan(scores).any():
        raise ValueError(f"fun returned NaN for {int(np.isnan(scores).sum())} of {m} individuals")
    return scores


# -------------------------------------------------------------------------- operators


def _counts(population_size, elite_count, crossover_fraction):
    """Return ``(n_elite, n_crossover, n_mutation, n_parents)`` for one generation.

    As in MATLAB's ``ga`` ("How the Genetic Algorithm Works", "Genetic Algorithm
    Options: Reproduction Options"): ``n_crossover = round(crossover_fraction *
    (P - n_elite))`` with MATLAB's ``round`` (halves away from zero, not Python's
    banker's rounding), ``n_mutation = P - n_elite - n_crossover`` and
    ``n_parents = 2 n_crossover + n_mutation`` (two parents per crossover child, one per
    mutation child).  For P = 40, 2 elites: ``(2, 30, 8, 68)``.
    """
    rest = population_size - elite_count
    n_crossover = math.floor(crossover_fraction * rest + 0.5)
    n_mutation = rest - n_crossover
    return elite_count, n_crossover, n_mutation, 2 * n_crossover + n_mutation


def _fitscaling_rank(scores, n_parents, order=None):
    """Rank fitness scaling (MATLAB ``fitscalingrank``): expectations for each individual.

    Sort the raw scores ascending (minimisation; ties keep their order, as MATLAB's
    stable ``sort``); the k-th best gets ``1/sqrt(k)``; rescale so the expectations sum
    to ``n_parents``.  MathWorks, "Genetic Algorithm Options: Fitness Scaling Options"
    (scaled score proportional to ``1/sqrt(r)``: "the square root makes poorly ranked
    individuals more nearly equal in score"; the "Fitness Scaling" overview page says
    "proportional to 1/n", which omits the square root).

    Parameters
    ----------
    scores : (P,) array_like
        Raw fitness values, lower is better.
    n_parents : int
        Number of parents the selection will draw.
    order : (P,) ndarray, optional
        ``np.argsort(scores, kind="stable")``, if the caller has it already.

    Returns
    -------
    (P,) ndarray
        Expectation of each individual (in the input order), summing to ``n_parents``.
    """
    scores = np.asarray(scores, dtype=float)
    if order is None:
        order = np.argsort(scores, kind="stable")
    expectation = np.empty(scores.size)
    expectation[order] = _rank_expectations(scores.size, n_parents)
    return expectation


@functools.cache
def _rank_expectations(population_size, n_parents):
    """The k-th best's expectation ``1/sqrt(k)``, scaled to sum to ``n_parents`` (read-only)."""
    raw = 1.0 / np.sqrt(np.arange(1, population_size + 1))
    out = raw * (n_parents / raw.sum())
    out.flags.writeable = False
    return out


def _selection_stochastic_uniform(expectation, n_parents, rng):
    """Stochastic uniform selection (MATLAB ``selectionstochunif``): parent indices.

    Lay the expectations end to end on a line of length ``n_parents`` (scaled to 1);
    walk it in ``n_parents`` equal steps starting from one uniform offset in the first
    step; each position selects the individual whose segment it falls in.  An
    individual with expectation ``e`` is therefore picked ``floor(e)`` or ``ceil(e)``
    times.  MathWorks, "Genetic Algorithm Options: Selection Options".

    Returns the indices in line order; ``ga`` shuffles them afterwards (done by the
    caller, as in MATLAB).
    """
    wheel = np.cumsum(expectation) / n_parents
    step = 1.0 / n_parents
    positions = step * (rng.random() + _float_range(n_parents))
    # First segment whose right end exceeds the position (MATLAB: position < wheel(j));
    # the clip guards against cumsum's last entry landing a rounding error below 1.
    return np.minimum(np.searchsorted(wheel, positions, side="right"), wheel.size - 1)


@functools.cache
def _float_range(n):
    """``0.0, 1.0, ..., n - 1`` (read-only): ``np.arange(n)`` as the floats it adds as."""
    out = np.arange(n, dtype=float)
    out.flags.writeable = False
    return out


def _crossover_scattered(parents1, parents2, rng):
    """Scattered crossover (MATLAB ``crossoverscattered``): one child per parent pair.

    Each gene comes from the first parent where a random bit is 1, else from the
    second.  Children of in-bound parents are in bounds.  MathWorks, "Genetic
    Algorithm Options: Crossover Options".
    """
    take_first = rng.random(parents1.shape) < 0.5
    return np.where(take_first, parents1, parents2)


def _next_step_exponent(exponent, improved):
    """Adaptive-feasible step update as an exponent ``k`` of ``step = 4**-k``.

    After a generation that improved the best score the step grows by 4 (capped at 1,
    ``k >= 0``), otherwise it shrinks by 4 (floored at ``sqrt(eps)``, ``k <= 13``).
    """
    if improved:
        return max(exponent - 1, 0)
    return min(exponent + 1, _STEP_EXPONENT_MAX)


def _mutation_adaptfeasible(parents, low, high, exponent, rng):
    """Adaptive feasible mutation (MATLAB ``mutationadaptfeasible``), one child per parent.

    MathWorks ("Genetic Algorithm Options: Mutation Options") documents that it
    "randomly generates directions that are adaptive with respect to the last
    successful or unsuccessful generation" and "chooses a direction and step length
    that satisfies bounds and linear constraints".  Our construction of that, for
    bounds only, vectorized over the children:

    - ``step = 4**-exponent`` (see :func:`_next_step_exponent`);
    - per child, an LTMADS positive basis (Audet & Dennis 2006, the one MATLAB's MADS
      poll uses): a lower-triangular matrix with diagonal ``+-1/sqrt(step)`` and
      integers in ``(-1/sqrt(step), 1/sqrt(step))`` below it, rows and columns
      randomly permuted; its ``n`` columns and their negatives give ``2n`` directions;
    - when the parent has active bounds (within ``_ACTIVE_TOL`` of the range), the
      unit directions along them, ``+-e_j`` for every variable ``j`` not at a bound
      (the generators of the null space of the active constraints);
    - every direction is scaled per variable by its range ``high - low``;
    - the directions are tried in random order: the first trial point
      ``x + step * d`` inside the bounds is the child; if none is, the child is a copy
      of the parent.

    Parameters
    ----------
    parents : (m, n) ndarray
        The parents, inside the bounds.
    low, high : (n,) ndarray
        Closed bounds.
    exponent : int
        Step exponent ``k``, ``0 <= k <= 13``.
    rng : numpy.random.Generator

    Returns
    -------
    (m, n) ndarray
        Children, inside the bounds.
    """
    m, n = parents.shape
    span = high - low
    step = 4.0**-exponent
    c = 2**exponent  # 1/sqrt(step), an exact integer
    below_diagonal, tangent = _adaptfeasible_constants(n)

    # One draw for all the randomness of this call, cut into its uses.
    u = rng.random((m, n * n + 3 * n + 4 * n))
    u_lower = u[:, : n * n].reshape(m, n, n)
    u_sign = u[:, n * n : n * n + n]
    # the row and the column permutation keys, sorted in one call (row by row, as two)
    u_perm = u[:, n * n + n : n * n + 3 * n].reshape(m, 2, n)
    u_order = u[:, n * n + 3 * n :]  # one key per direction: 2n basis, 2n tangent

    # LTMADS basis: integers in {-(c-1), ..., c-1} strictly below the diagonal, +-c on it,
    # then rows and columns permuted; its columns are the directions.
    lower = np.where(below_diagonal, np.floor(u_lower * (2 * c - 1)) - (c - 1), 0.0)
    diag, rows_m = np.arange(n), np.arange(m)
    lower[:, diag, diag] = np.where(u_sign < 0.5, -c, c)
    perm = np.argsort(u_perm, axis=2)
    rows, cols = perm[:, 0], perm[:, 1]
    directions = lower[rows_m[:, None, None], rows[:, None, :], cols[:, :, None]]
    directions = np.concatenate([directions, -directions], axis=1)  # (m, 2n, n genes)
    keys = u_order[:, : 2 * n]

    active = (parents - low <= _ACTIVE_TOL * span) | (high - parents <= _ACTIVE_TOL * span)
    has_active = active.any(axis=1, keepdims=True)
    if has_active.any():
        # Tangent directions exist only for children with an active bound; elsewhere
        # they are masked out below.  Skipping the block when no child has one gives
        # the same children, since the keys of the basis directions keep their order.
        directions = np.concatenate([directions, np.broadcast_to(tangent, (m, 2 * n, n))], axis=1)
        keys = u_order
    trials = parents[:, None, :] + (step * span) * directions
    inside = ((trials >= low) & (trials <= high)).all(axis=2)
    if has_active.any():
        free = ~active & has_active
        inside[:, 2 * n :] &= np.concatenate([free, free], axis=1)

    order = np.argsort(keys, axis=1)
    inside_in_order = inside[rows_m[:, None], order]
    first = order[rows_m, np.argmax(inside_in_order, axis=1)]
    found = inside_in_order.any(axis=1)
    return np.where(found[:, None], trials[rows_m, first], parents)


@functools.cache
def _adaptfeasible_constants(n):
    """Strictly-lower-triangular mask ``(n, n)`` and the ``2n`` unit directions ``+-e_j``."""
    eye = np.eye(n)
    below = np.tri(n, k=-1, dtype=bool)
    tangent = np.concatenate([eye, -eye])
    below.flags.writeable = False
    tangent.flags.writeable = False
    return below, tangent


def _mutation_gaussian(parents, low, high, generation, max_generations, rng):
    """Gaussian mutation (MATLAB ``mutationgaussian``), clipped to the bounds.

    Adds to every gene a normal number with standard deviation
    ``sigma_k = scale * (1 - shrink * k / max_generations) * (high - low)``, where ``k``
    is the number of completed generations and ``scale = shrink = 1`` (MATLAB's
    defaults), so sigma falls linearly from the full range to 0 at the last
    generation.  MathWorks, "Genetic Algorithm Options: Mutation Options" and "Vary
    Mutation and Crossover".

    Departure from MATLAB: the children are clipped to the bounds.  MATLAB's
    ``mutationgaussian`` does no bound handling; our problem needs every individual
    feasible.
    """
    sigma = (1.0 - generation / max_generations) * (high - low)
    children = parents + sigma * rng.standard_normal(parents.shape)
    return np.clip(children, low, high)


# ---------------------------------------------------------------------------- solver


def minimize(
    fun: Callable[[np.ndarray], np.ndarray],
    bounds: Sequence[tuple[float, float]] | Bounds,
    *,
    population_size: int = 40,
    elite_count: int = 2,
    crossover_fraction: float = 0.8,
    mutation: str = "adaptfeasible",
    max_generations: int | None = None,
    max_stall_generations: int = 50,
    function_tolerance: float = 1e-6,
    initial_population: np.ndarray | None = None,
    x0: np.ndarray | None = None,
    rng: int | np.random.Generator | None = None,
    callback: Callable[[OptimizeResult], bool | None] | None = None,
) -> OptimizeResult:
    """Minimise ``fun`` over a box with a genetic algorithm that mirrors MATLAB's ``ga``.

    Parameters
    ----------
    fun : callable
        Vectorized objective: ``fun(X)`` with ``X`` of shape ``(m, n)`` (one individual
        per row, passed read-only) returns the ``m`` fitness values, lower is better.
        ``+inf`` is allowed (e.g. a penalty), NaN is an error.
    bounds : sequence of (low, high) pairs or scipy.optimize.Bounds
        Closed bounds ``low <= x <= high``, finite, ``low < high``; their number is the
        number of variables ``n``.
    population_size : int, optional
        ``P >= 2``.  Default 40, the paper's value (MATLAB's default was 20 up to
        R2013b; 50 or 200 later).
    elite_count : int, optional
        Individuals copied unchanged, ``0 <= elite_count < P``.  Default 2 (MATLAB:
        2 up to R2013b, ``ceil(0.05 P)`` = 2 for P = 40 later).  With 0 the best
        individual can be lost and ``history["best"]`` need not decrease.
    crossover_fraction : float, optional
        Fraction in [0, 1] of the non-elite children made by crossover.  Default 0.8.
    mutation : {"adaptfeasible", "gaussian"}, optional
        ``"adaptfeasible"`` (MATLAB's default when there are bounds) or ``"gaussian"``
        (MATLAB's unconstrained default; here clipped to the bounds, a departure).
    max_generations : int, optional
        Generation limit.  Default ``100 * n``, MATLAB's since R2014a; the toolbox of
        the paper's era used 100 whatever ``n`` (pass ``max_generations=100`` for it).
    max_stall_generations : int, optional
        Window ``W`` of the stall test.  Default 50.
    function_tolerance : float, optional
        Tolerance ``>= 0`` of the stall test.  Default 1e-6.
    initial_population : (m, n) array_like, optional
        First ``1 <= m <= P`` individuals, inside the bounds; the other ``P - m`` are
        created uniformly, as MATLAB's ``InitialPopulationMatrix``.
    x0 : (n,) array_like, optional
        A warm start (the minimizer contract's ``x0``): the first row of the initial
        population, before ``initial_population``'s rows.
    rng : int, numpy.random.Generator or None, optional
        Seed or generator (through :func:`numpy.random.default_rng`).  A given
        Generator is advanced; the same int seed gives an identical result.
    callback : callable, optional
        Called after every generation, the last included, as
        ``callback(intermediate_result)`` with an
        :class:`~scipy.optimize.OptimizeResult` holding ``x``, ``fun``, ``nit``,
        ``nfev``, ``population`` and ``population_fun`` of that generation (do not
        modify its arrays).  A true return value stops the run (like scipy; MATLAB's
        output function ``stop``).

    Returns
    -------
    OptimizeResult
        ``x`` (best individual of the final population, as MATLAB), ``fun`` (its value),
        ``nit`` (generations run), ``nfev`` (objective evaluations, counting each
        individual once: ``P + nit * (P - elite_count)`` since elite scores are reused),
        ``status`` (MATLAB's exitflag: 1 stall/tolerance test, 0 generation limit,
        -1 callback stop), ``success`` (True for status 1 or 0: the run ended by one of
        the solver's own stopping rules), ``message``, ``population`` ``(P, n)`` and
        ``population_fun`` ``(P,)`` (final), and ``history``: a dict of two arrays of
        length ``nit + 1``, ``history["best"][g]`` and ``history["mean"][g]`` the best and
        mean fitness of generation ``g`` (0 is the initial population).

    Notes
    -----
    Creation: uniform in the bounds (``gacreationuniform``, MATLAB's default for bound
    constraints).  Each generation then follows MATLAB's ``ga`` (MathWorks, "How the
    Genetic Algorithm Works"): rank scaling (:func:`_fitscaling_rank`), stochastic
    uniform selection (:func:`_selection_stochastic_uniform`) and a shuffle of the
    parents, the elites, scattered crossover on consecutive parent pairs
    (:func:`_crossover_scattered`), mutation of the remaining parents
    (:func:`_mutation_adaptfeasible` or :func:`_mutation_gaussian`).  For P = 40:
    2 elites, 30 crossover children, 8 mutation children, 68 parents
    (:func:`_counts`).  The adaptive-feasible step is 1 in the first generation;
    after generation ``g`` it is multiplied by 4 (capped at 1) if ``best[g] <
    best[g-1]``, else divided by 4 (floored at ``sqrt(eps)``).

    Stopping, checked after every generation ``g`` in MATLAB's order:

    1. ``g >= max_generations``: status 0.
    2. The average relative change of the best value over the last ``W``
       generations (MATLAB's default ``StallTest='averageChange'``, R2014a and later),
       ``|B[g-W+1] - B[g]| / (W * max(1, |B[g]|)) <= function_tolerance``, once
       ``g >= W``: status 1.  The toolbox of the paper's era used a geometrically
       weighted window instead; it is not offered here.
    3. ``callback`` returned True: status -1, ``success`` False.

    Examples
    --------
    >>> import numpy as np
    >>> from ellipse_planner.ga import minimize
    >>> res = minimize(lambda X: ((X - 0.3) ** 2).sum(axis=1), [(0, 1)] * 6, rng=1)
    >>> bool(np.abs(res.x - 0.3).max() < 1e-3), res.status
    (True, 1)
    """
    low, high = _parse_bounds(bounds)
    n = low.size
    population_size = _integer("population_size", population_size, 2)
    elite_count = _integer("elite_count", elite_count, 0)
    if elite_count >= population_size:
        raise ValueError(
            f"elite_count must be < population_size = {population_size} (got {elite_count})"
        )
    crossover_fraction = _real("crossover_fraction", crossover_fraction)
    if not 0.0 <= crossover_fraction <= 1.0:
        raise ValueError(f"crossover_fraction must be in [0, 1] (got {crossover_fraction!r})")
    if mutation not in MUTATIONS:
        raise ValueError(f"mutation must be one of {MUTATIONS} (got {mutation!r})")
    max_generations = (
        100 * n if max_generations is None else _integer("max_generations", max_generations, 1)
    )
    window = _integer("max_stall_generations", max_stall_generations, 1)
    function_tolerance = _real("function_tolerance", function_tolerance)
    if not function_tolerance >= 0.0:  # also refuses NaN
        raise ValueError(f"function_tolerance must be >= 0 (got {function_tolerance!r})")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None (got {callback!r})")
    rng = np.random.default_rng(rng)

    population = rng.uniform(low, high, size=(population_size, n))
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float).reshape(1, n)
        initial_population = (x0 if initial_population is None else
                              np.vstack([x0, np.asarray(initial_population, dtype=float)]))
    if initial_population is not None:
        given = np.asarray(initial_population, dtype=float)
        if given.ndim == 1 and n == 1:
            given = given[:, None]
        if given.ndim != 2 or given.shape[1] != n or not 1 <= given.shape[0] <= population_size:
            raise ValueError(
                f"initial_population must have shape (m, {n}) with 1 <= m <= "
                f"population_size = {population_size} (got shape {given.shape})"
            )
        if not ((given >= low) & (given <= high)).all():
            raise ValueError("initial_population must lie inside bounds (some entries do not)")
        population[: given.shape[0]] = given

    n_elite, n_crossover, _, n_parents = _counts(population_size, elite_count, crossover_fraction)
    scores = _evaluate(fun, population)
    nfev = population_size
    best = np.empty(max_generations + 1)
    mean = np.empty(max_generations + 1)
    # (a sum over the count is what mean() computes, without its Python overhead)
    best[0], mean[0] = scores.min(), scores.sum() / scores.size
    exponent = 0  # adaptive-feasible step 4**-0 = 1

    status = _STATUS_MAX_GENERATIONS
    for generation in range(1, max_generations + 1):
        ranked = np.argsort(scores, kind="stable")
        expectation = _fitscaling_rank(scores, n_parents, ranked)
        parents = rng.permutation(_selection_stochastic_uniform(expectation, n_parents, rng))
        elites = ranked[:n_elite]

        pairs = population[parents[: 2 * n_crossover]]
        crossover_kids = _crossover_scattered(pairs[0::2], pairs[1::2], rng)
        mutation_parents = population[parents[2 * n_crossover :]]
        if mutation == "adaptfeasible":
            mutation_kids = _mutation_adaptfeasible(mutation_parents, low, high, exponent, rng)
        else:
            mutation_kids = _mutation_gaussian(
                mutation_parents, low, high, generation - 1, max_generations, rng
            )

        kids = np.concatenate([crossover_kids, mutation_kids])
        population = np.concatenate([population[elites], kids])
        scores = np.concatenate([scores[elites], _evaluate(fun, kids)])
        nfev += kids.shape[0]

        best[generation], mean[generation] = scores.min(), scores.sum() / scores.size
        exponent = _next_step_exponent(exponent, best[generation] < best[generation - 1])

        stop_requested = False
        if callback is not None:
            i = int(np.argmin(scores))
            intermediate = OptimizeResult(
                x=population[i],
                fun=scores[i],
                nit=generation,
                nfev=nfev,
                population=population,
                population_fun=scores,
            )
            stop_requested = bool(callback(intermediate))

        if generation >= max_generations:
            status = _STATUS_MAX_GENERATIONS
            break
        if generation >= window:
            change = abs(best[generation - window + 1] - best[generation]) / (
                window * max(1.0, abs(best[generation]))
            )
            if change <= function_tolerance:
                status = _STATUS_TOLERANCE
                break
        if stop_requested:
            status = _STATUS_CALLBACK
            break

    messages = {
        _STATUS_TOLERANCE: "Optimization terminated: average change in the fitness value "
        f"less than function_tolerance = {function_tolerance:g}.",
        _STATUS_MAX_GENERATIONS: "Optimization terminated: maximum number of generations "
        f"(max_generations = {max_generations}) reached.",
        _STATUS_CALLBACK: "Optimization terminated: callback requested stop.",
    }
    i = int(np.argmin(scores))
    return OptimizeResult(
        x=population[i].copy(),
        fun=float(scores[i]),
        nit=generation,
        nfev=nfev,
        status=status,
        success=status in (_STATUS_TOLERANCE, _STATUS_MAX_GENERATIONS),
        message=messages[status],
        population=population,
        population_fun=scores,
        history={"best": best[: generation + 1].copy(), "mean": mean[: generation + 1].copy()},
    )
