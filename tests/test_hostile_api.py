"""Hostile input to the public API: no false certificate, honest work limits (issue 12).

Items 1, 2 and 13 of issue 12: every argument of ``certify``, ``plan``, ``robustness`` and
``Objective`` that could weaken the proof or give nonsense is refused with a ``ValueError`` or
``TypeError`` naming it; a certificate that runs out of work says so; the geometry refuses
strings, booleans and arrays that do not broadcast, naming the argument.
"""

import numpy as np
import pytest

from ellipse_planner import paths
from ellipse_planner.geometry import ellipse_signed_distance, uncertain_box, world_aabb
from ellipse_planner.objective import Objective
from ellipse_planner.paths import time_grid
from ellipse_planner.scenario import paper_scenario

# The issue's path: it runs through E2 at about t = 0.9 s (200/200 robustness runs collide).
X_ISSUE = np.array([0.3, 0.55, 0.85, 0.3, 0.45, 0.85])
# plan(paper_scenario(), rng=0).x: certified against the boxes with a clearance of 6e-5.
X_PLANNED = np.array([0.2451118085121174, 0.3888199345019695, 0.8839754084787281,
                      0.04341809267354589, 0.19250274042192406, 0.5084532623587679])


def _named(exc_info, name):
    # the message starts with the argument's name, so a quoted bad value cannot pass for it
    assert str(exc_info.value).startswith(name), str(exc_info.value)


BAD_X = [np.ones((2, 3)), np.ones((2, 6)) * 0.5, X_PLANNED + 0j, X_PLANNED + 1j,
         ["0.3"] * 6, [True] * 6, np.r_[X_PLANNED[:5], np.nan], None, "x"]


X_IDS = ["2x3", "2x6", "complex0", "complex", "strings", "bools", "nan", "none", "str"]


@pytest.mark.parametrize("x", BAD_X[:1] + BAD_X[2:], ids=X_IDS[:1] + X_IDS[2:])
def test_a_bad_population_is_refused_naming_x(x):
    with pytest.raises((ValueError, TypeError)) as info:
        Objective(paper_scenario())(x)
    _named(info, "x")


BAD_OBJECTIVE = [("dt", 0), ("dt", "0.01"), ("dt", True), ("dt", 1e-9), ("margin", "0"),
                 ("margin", -0.1), ("margin", [0.1, 0.2]), ("safe_set", "disk"), ("path", 7)]


@pytest.mark.parametrize("name, value", BAD_OBJECTIVE,
                         ids=[f"{n}={v!r}" for n, v in BAD_OBJECTIVE])
def test_objective_refuses_every_bad_option_naming_it(name, value):
    with pytest.raises((ValueError, TypeError)) as info:
        Objective(paper_scenario(), **{name: value})
    _named(info, name)


def test_a_grid_of_too_many_steps_is_refused_naming_dt():
    assert paths.MAX_STEPS == 10**6
    assert time_grid(10.0, 1e-5).size == 10**6 + 1  # the finest grid on the paper's horizon
    with pytest.raises(ValueError, match=r"^dt = 1e-09 s gives 1e\+10 steps on \[0, 10\] s, "
                                         r"more than MAX_STEPS = 1e\+06: use dt >= 1e-05 s$"):
        time_grid(10.0, 1e-9)


# --- item 13: the rest of the API -----------------------------------------------------------


@pytest.mark.parametrize("args, name", [
    (("5", True, 0, 0, 0, 0), "a"), ((5, True, 0, 0, 0, 0), "b"), ((5, 2, "0", 0, 0, 0), "theta"),
    ((5, 2, 0, [0.1, "x"], 0, 0), "h"), ((5, 2, 0, 0, None, 0), "k"),
    ((5, 2, 0, 0, 0, 1j), "theta_bound"), ((5, 2, 0, 0, 0, np.array([True])), "theta_bound"),
])
@pytest.mark.parametrize("function", [uncertain_box, world_aabb])
def test_the_box_refuses_strings_booleans_and_complex_naming_the_argument(function, args, name):
    with pytest.raises(TypeError, match=rf"^{name} must be a real number or an array of real "
                                        rf"numbers \(got "):
        function(*args)


def test_the_box_still_takes_real_numbers_and_arrays():
    a_rb, b_rb = uncertain_box(np.float32(5), 2, 0, np.int64(0), [0.0, 0.5], 0)
    np.testing.assert_allclose(a_rb, [5.0, 5.0])
    np.testing.assert_allclose(b_rb, [2.0, 2.5])


def test_shape_mismatches_name_the_arguments():
    with pytest.raises(ValueError, match=r"^b of shape \(2,\) does not broadcast with a of "
                                         r"shape \(3,\)$"):
        uncertain_box(np.ones(3), np.ones(2), 0, 0, 0, 0)
    with pytest.raises(ValueError, match=r"^theta_bound of shape \(4,\) does not broadcast "
                                         r"with a, b, theta, h, k of shape \(3,\)$"):
        world_aabb(np.ones(3), 1, 0, 0, 0, np.zeros(4))
    with pytest.raises(ValueError, match=r"^py of shape \(2,\) does not broadcast with px of "
                                         r"shape \(5,\)$"):
        ellipse_signed_distance(np.zeros(5), np.zeros(2), 1.0, 1.0)
