"""Optimisers for :func:`~ellipse_planner.planner.plan`, behind one contract, in one registry.

The contract is scipy's, for a bound-constrained, vectorized objective::

    minimizer(fun, bounds, *, rng=None, **options) -> scipy.optimize.OptimizeResult

``fun`` takes a population ``X`` of shape ``(m, n)`` and returns ``(m,)`` fitness values
(lower is better); ``bounds`` is a sequence of ``(low, high)``; ``rng`` an int seed or a
``numpy.random.Generator``; ``plan(x0=...)`` (a warm start) adds the keyword ``x0``, a point
inside the bounds the method should start from (the GA puts it into its first population, DE
passes it to scipy's ``x0``); a minimizer that cannot take it need not accept it. The result
has ``x``, ``fun``, ``nit``, ``nfev`` (individuals evaluated) and ``message``, and, where
the method has a population, ``population`` and ``population_fun`` (the final population and
its fitness), which the planner's repair step
(:func:`~ellipse_planner.certify.certify_best`) ranks.
A method without one gives just
``x``; the planner then certifies that.

:data:`MINIMIZERS` holds ``"ga"``, the MATLAB-faithful GA of the paper
(:func:`ellipse_planner.ga.minimize`, the default), and ``"de"``, scipy's
``differential_evolution`` (:func:`de_minimize`).  Any callable with the contract can be
passed to ``plan(minimizer=...)`` directly, or registered by name with
:func:`register_minimizer` (the command line's ``--minimizer`` choices read the registry).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import OptimizeResult, differential_evolution

from . import ga
from .checks import check_count, register

__all__ = ["MINIMIZERS", "de_minimize", "get_minimizer", "register_minimizer", "result_population"]


def de_minimize(fun, bounds, *, rng=None, max_nfev=None, popsize=15, x0=None, **options):
    """scipy's ``differential_evolution`` with the minimizer contract (module docstring).

    Vectorized (scipy passes ``x`` as ``(n, S)``; it is transposed here for ``fun``), with
    ``updating="deferred"`` (which vectorization needs) and ``polish=False`` (L-BFGS-B on the
    paper's piecewise-constant collision count would only spend evaluations).

    Parameters
    ----------
    fun, bounds, rng
        As in the module docstring.
    max_nfev : int, optional
        Budget in individuals.  Given, the run spends all of it (``tol=0``): ``maxiter`` is
        the largest with ``popsize * n * (maxiter + 1) <= max_nfev`` (a Latin-hypercube
        initial population plus ``maxiter`` generations).  Default: scipy's own stopping
        rules (``maxiter=1000``, ``tol=0.01``).
    popsize : int
        scipy's population multiplier (``popsize * n`` individuals).
    **options
        Passed to ``differential_evolution`` (``strategy``, ``mutation``, ``recombination``,
        ``callback``, ...).

    Returns
    -------
    scipy.optimize.OptimizeResult
        scipy's result, with ``nfev`` counting individuals (scipy's counts calls of the
        vectorized function, one per generation), ``population`` and ``population_fun``.
    """
    n = len(bounds)
    popsize = check_count("popsize", popsize, 1)
    per_generation = popsize * n
    settings = dict(strategy="best1bin", polish=False, init="latinhypercube")
    if max_nfev is not None:
        max_nfev = check_count("max_nfev", max_nfev, 1)
        maxiter = max_nfev // per_generation - 1
        if maxiter < 1:
            raise ValueError(f"max_nfev must be >= 2 * popsize * {n} = {2 * per_generation} "
                             f"(got {max_nfev!r})")
        settings.update(maxiter=maxiter, tol=0.0)
    settings.update(options)
    if x0 is not None:
        settings["x0"] = np.asarray(x0, dtype=float)
    nfev = 0

    def vectorized(xt):  # (n, S) from scipy -> (S, n) for the objective
        nonlocal nfev
        nfev += xt.shape[1]
        return fun(xt.T)

    res = differential_evolution(vectorized, bounds, popsize=popsize, rng=rng, vectorized=True,
                                 updating="deferred", **settings)
    return OptimizeResult(x=res.x, fun=float(res.fun), nit=res.nit, nfev=nfev,
                          success=res.success, message=res.message,
                          population=res.population, population_fun=res.population_energies)


#: Minimizers by name (module docstring).
MINIMIZERS = {"ga": ga.minimize, "de": de_minimize}


def register_minimizer(name, minimizer):
    """Add ``minimizer`` (the contract of the module docstring) to :data:`MINIMIZERS`."""
    if not callable(minimizer):
        raise TypeError(f"minimizer must be callable (got {minimizer!r})")
    return register(MINIMIZERS, name, minimizer, "minimizer")


def get_minimizer(minimizer):
    """The callable for a registered name, or ``minimizer`` itself if it is callable."""
    if callable(minimizer):
        return minimizer
    if isinstance(minimizer, str) and minimizer in MINIMIZERS:
        return MINIMIZERS[minimizer]
    raise ValueError(f"minimizer must be one of {tuple(MINIMIZERS)} or a callable "
                     f"(got {minimizer!r})")


def result_population(res):
    """``(population, population_fun)`` of a minimizer's result, or ``x`` alone as one row."""
    pop = getattr(res, "population", None)
    if pop is None:
        return np.atleast_2d(np.asarray(res.x, dtype=float)), np.array([float(res.fun)])
    return np.asarray(pop, dtype=float), np.asarray(res.population_fun, dtype=float)
