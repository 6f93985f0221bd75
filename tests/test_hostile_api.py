"""Hostile input to the public API: no false certificate, honest work limits (issue 12).

Items 1, 2 and 13 of issue 12: every argument of ``certify``, ``plan``, ``robustness`` and
``Objective`` that could weaken the proof or give nonsense is refused with a ``ValueError`` or
``TypeError`` naming it; a certificate that runs out of work says so; the geometry refuses
strings, booleans and arrays that do not broadcast, naming the argument.
"""

import importlib
import os
import resource
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ellipse_planner import paths
from ellipse_planner.certify import certify, certify_best
from ellipse_planner.geometry import ellipse_signed_distance, uncertain_box, world_aabb
from ellipse_planner.objective import Objective
from ellipse_planner.paths import paper_path, time_grid
from ellipse_planner.planner import plan
from ellipse_planner.robustness import robustness, samples_in_uncertain_set
from ellipse_planner.safe_sets import SAFE_SETS, safe_set_value
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid, paper_scenario

# The module, not the function that the package exports under the same name.
rb = importlib.import_module("ellipse_planner.robustness")

# The issue's path: it runs through E2 at about t = 0.9 s (200/200 robustness runs collide).
X_ISSUE = np.array([0.3, 0.55, 0.85, 0.3, 0.45, 0.85])
# plan(paper_scenario(), rng=0).x: certified against the boxes with a clearance of 6e-5.
X_PLANNED = np.array([0.2451118085121174, 0.3888199345019695, 0.8839754084787281,
                      0.04341809267354589, 0.19250274042192406, 0.5084532623587679])
# Along y = 0 to (0.9, 0), then up x ~ 1: at least 0.25 from the obstacle of FAST_SCENARIO.
X_AROUND = np.array([0.9, 1.0, 1.0, 0.0, 0.2, 0.6])


def _named(exc_info, name):
    # the message starts with the argument's name, so a quoted bad value cannot pass for it
    assert str(exc_info.value).startswith(name), str(exc_info.value)


# --- item 1: a certificate never lies -------------------------------------------------------


def test_the_issue_path_is_not_certified_and_weakening_options_are_refused():
    sc = paper_scenario()
    cert = certify(sc, X_ISSUE)
    assert not cert.certified and cert.reason == "collision" and cert.obstacle == "E2"
    assert 0.85 < cert.t_fail < 0.95
    with pytest.raises(ValueError, match=r"^n_initial must be an integer >= 1 \(got 0\)$"):
        certify(sc, X_ISSUE, n_initial=0)
    with pytest.raises(ValueError, match=r"^margin must be a finite number >= 0 \(got -1\)$"):
        certify(sc, X_ISSUE, margin=-1)


BAD_CERTIFY = [
    ("margin", "0.1"), ("margin", True), ("margin", [0.0, 0.1]), ("margin", np.nan),
    ("margin", np.inf), ("margin", None), ("margin", 1j),
    ("min_step", 0.0), ("min_step", -1e-9), ("min_step", np.nan), ("min_step", np.inf),
    ("min_step", "1e-9"), ("min_step", True),
    ("n_initial", 0), ("n_initial", 1.5), ("n_initial", True), ("n_initial", "64"),
    ("n_initial", np.nan), ("n_initial", np.inf), ("n_initial", None),
    ("max_evaluations", 0), ("max_evaluations", 2.5), ("max_evaluations", np.inf),
    ("max_evaluations", np.nan), ("max_evaluations", "1000"),
    ("safe_set", None), ("safe_set", "disk"), ("safe_set", 3),
    ("path", 3),
]


@pytest.mark.parametrize("name, value", BAD_CERTIFY,
                         ids=[f"{n}={v!r}" for n, v in BAD_CERTIFY])
def test_certify_refuses_every_bad_option_naming_it(name, value):
    with pytest.raises((ValueError, TypeError)) as info:
        certify(paper_scenario(), X_PLANNED, **{name: value})
    _named(info, name)


BAD_X = [np.ones((2, 3)), np.ones((2, 6)) * 0.5, X_PLANNED + 0j, X_PLANNED + 1j,
         ["0.3"] * 6, [True] * 6, np.r_[X_PLANNED[:5], np.nan], None, "x"]


X_IDS = ["2x3", "2x6", "complex0", "complex", "strings", "bools", "nan", "none", "str"]


@pytest.mark.parametrize("x", BAD_X, ids=X_IDS)
@pytest.mark.parametrize("call", [certify, lambda sc, x: robustness(sc, x, runs=2)],
                         ids=["certify", "robustness"])
def test_a_bad_path_is_refused_naming_x(x, call):
    with pytest.raises((ValueError, TypeError)) as info:
        call(paper_scenario(), x)
    _named(info, "x")


@pytest.mark.parametrize("x", BAD_X[:1] + BAD_X[2:], ids=X_IDS[:1] + X_IDS[2:])
def test_a_bad_population_is_refused_naming_x(x):
    with pytest.raises((ValueError, TypeError)) as info:
        Objective(paper_scenario())(x)
    _named(info, "x")


BAD_PLAN = [
    ("dt", 0), ("dt", -0.01), ("dt", np.nan), ("dt", np.inf), ("dt", "0.01"), ("dt", True),
    ("dt", [0.01]), ("dt", 1e-9),
    ("margin", "a"), ("margin", True), ("margin", np.nan), ("margin", -1), ("margin", [0.1]),
    ("rng", -1), ("rng", "abc"), ("rng", 1.5), ("rng", True),
    ("n_certify", 0), ("n_certify", np.inf), ("max_attempts", 0), ("max_attempts", "3"),
    ("n_starts", 0), ("n_starts", np.nan),
    ("mode", "fast"), ("mode", None), ("mode", ["paper"]),
    ("safe_set", "disk"), ("minimizer", "newton"),
]


@pytest.mark.parametrize("name, value", BAD_PLAN, ids=[f"{n}={v!r}" for n, v in BAD_PLAN])
def test_plan_refuses_every_bad_option_naming_it(name, value):
    with pytest.raises((ValueError, TypeError)) as info:
        plan(paper_scenario(), **{name: value})
    _named(info, name)


BAD_ROBUSTNESS = [
    ("runs", 0), ("runs", 1.5), ("runs", True), ("runs", "500"), ("runs", np.nan),
    ("runs", np.inf), ("runs", 10**7 + 1),
    ("dt", 0), ("dt", "0.01"), ("dt", True), ("dt", 1e-9),
    ("rng", -1), ("rng", "abc"), ("rng", 2.5),
    ("keep_curves", "no"), ("keep_curves", 1), ("keep_curves", np.array([True, False])),
    ("perturbation", "gaussian"), ("perturbation", None), ("perturbation", ["iid"]),
    ("progress", "print"),
    ("curve_tolerance", -1e-3), ("curve_tolerance", np.nan), ("curve_tolerance", "1"),
    ("curve_tolerance", True),
]


@pytest.mark.parametrize("name, value", BAD_ROBUSTNESS,
                         ids=[f"{n}={v!r}" for n, v in BAD_ROBUSTNESS])
def test_robustness_refuses_every_bad_option_naming_it(name, value):
    with pytest.raises((ValueError, TypeError)) as info:
        robustness(paper_scenario(), X_PLANNED, **{name: value})
    _named(info, name)


def test_keeping_too_many_curves_is_refused():
    with pytest.raises(ValueError, match=r"^keep_curves=True would keep 20020000 values "
                                         r"\(runs x samples\), more than 2e\+07: "):
        robustness(paper_scenario(), X_PLANNED, runs=20_000, keep_curves=True)


BAD_OBJECTIVE = [("dt", 0), ("dt", "0.01"), ("dt", True), ("dt", 1e-9), ("margin", "0"),
                 ("margin", -0.1), ("margin", [0.1, 0.2]), ("safe_set", "disk"), ("path", 7)]


@pytest.mark.parametrize("name, value", BAD_OBJECTIVE,
                         ids=[f"{n}={v!r}" for n, v in BAD_OBJECTIVE])
def test_objective_refuses_every_bad_option_naming_it(name, value):
    with pytest.raises((ValueError, TypeError)) as info:
        Objective(paper_scenario(), **{name: value})
    _named(info, name)


def test_certify_best_refuses_fitness_of_the_wrong_shape():
    sc = paper_scenario()
    obj = Objective(sc)
    with pytest.raises(ValueError) as info:
        certify_best(sc, np.array([X_PLANNED, X_ISSUE]), [1.0], obj)
    _named(info, "candidate_fun")


def test_a_grid_of_too_many_steps_is_refused_naming_dt():
    assert paths.MAX_STEPS == 10**6
    assert time_grid(10.0, 1e-5).size == 10**6 + 1  # the finest grid on the paper's horizon
    with pytest.raises(ValueError, match=r"^dt = 1e-09 s gives 1e\+10 steps on \[0, 10\] s, "
                                         r"more than MAX_STEPS = 1e\+06: use dt >= 1e-05 s$"):
        time_grid(10.0, 1e-9)


# The Objective on a grid of 10^5 samples over [0, horizon] (the path, then the wait at the
# goal), built once per safe set: its collision count is the dense check.
_DENSE = {}


def _dense_collisions(sc, x, safe_set):
    if safe_set not in _DENSE:
        _DENSE[safe_set] = Objective(sc, dt=sc.horizon / 1e5, safe_set=safe_set)
    obj = _DENSE[safe_set]
    assert obj.t.size + obj.t_wait.size == 100_001
    return int(obj.collisions(x)[0])


# Paths around the obstacles, proved clear with some room, and the planned path, which grazes
# a box: with noise, the borderline cases a false proof would show up in.
_ROOMY = [np.array([0.5, 1.0, 1.0, 0.0, 0.0, 0.5]), np.array([0.0, 0.0, 0.5, 0.5, 1.0, 1.0])]
_noise = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(np.array)
_paths = st.one_of(
    st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6).map(np.array),
    st.tuples(st.sampled_from(_ROOMY), _noise).map(lambda p: p[0] + 0.02 * p[1]),
    _noise.map(lambda d: X_PLANNED + 0.002 * d),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=_paths, margin=st.one_of(st.just(0.0), st.floats(0.0, 0.005)),
       min_step=st.floats(1e-9, 0.01), n_initial=st.integers(1, 300),
       max_evaluations=st.one_of(st.integers(1, 3000), st.just(2_000_000)),
       safe_set=st.sampled_from(sorted(SAFE_SETS)))
def test_a_certified_path_has_no_sample_inside_a_safe_set(x, margin, min_step, n_initial,
                                                          max_evaluations, safe_set):
    sc = paper_scenario()
    cert = certify(sc, x, margin=margin, min_step=min_step, n_initial=n_initial,
                   max_evaluations=max_evaluations, safe_set=safe_set)
    assert cert.evaluations <= max_evaluations
    if cert.certified:
        assert cert.clearance > 0
        assert _dense_collisions(sc, x, safe_set) == 0


# --- item 2: a certificate that runs out of work says so ------------------------------------


def _fast_scenario():
    # An obstacle that oscillates at 1e12 rad/s: no interval longer than ~1e-11 s can be
    # proved clear, so certification runs out of work (or steps) everywhere.
    fast = Obstacle("E", 0.1, 0.05, Sinusoid(0.5, ((0.05, 1e12, 0.0),)), Sinusoid(0.5),
                    Sinusoid(0.0))
    return Scenario(obstacles=(fast,))


def test_running_out_of_work_is_not_called_a_collision():
    sc = _fast_scenario()
    assert Objective(sc, dt=1e-4).collisions(X_AROUND)[0] == 0  # no sample is inside
    cert = certify(sc, X_AROUND)
    assert not cert.certified
    assert (cert.reason, cert.t_fail, cert.obstacle) == ("work limit", 0.0, "E")
    assert cert.evaluations == 2_000_000  # the default limit, not a round beyond it
    assert cert.message == "could not prove clearance near t = 0 s with E, work limit reached"


def test_a_later_collision_is_not_reported_where_the_work_ran_out():
    # The diagonal runs through the fast obstacle at t = 3.5 s, and starts 0.6 away from it:
    # this gave "collision at t = 0 s" after 3.77 million evaluations.
    x = np.array([2, 4, 6, 2, 4, 6]) / 7
    cert = certify(_fast_scenario(), x)
    assert (cert.reason, cert.t_fail, cert.evaluations) == ("work limit", 0.0, 2_000_000)
    assert cert.message == "could not prove clearance near t = 0 s with E, work limit reached"


@pytest.mark.parametrize("max_evaluations", [1, 2, 7, 63, 64, 65, 100, 129, 500, 911])
def test_max_evaluations_is_never_overshot(max_evaluations):
    sc = paper_scenario()
    assert certify(sc, X_PLANNED).evaluations == 912  # what the proof needs
    cert = certify(sc, X_PLANNED, max_evaluations=max_evaluations)
    assert cert.evaluations == max_evaluations
    assert not cert.certified and cert.reason == "work limit"
    assert cert.message.startswith("could not prove clearance near t = ")
    assert cert.message.endswith(", work limit reached")
    assert certify(sc, X_PLANNED, max_evaluations=912).certified


@pytest.mark.parametrize("max_evaluations", range(50, 1000, 25))
def test_the_earliest_failure_gives_its_own_reason_and_time(max_evaluations):
    sc = paper_scenario()
    cert = certify(sc, X_ISSUE, max_evaluations=max_evaluations)
    assert not cert.certified and cert.evaluations <= max_evaluations
    if cert.reason == "collision":  # the path enters the box within a microsecond
        (obstacle,) = (o for o in sc.obstacles if o.name == cert.obstacle)
        t = np.linspace(cert.t_fail, cert.t_fail + 1e-6, 1001)
        p = paper_path(sc).positions(X_ISSUE[None], t)[0]
        assert safe_set_value(obstacle, p[:, 0], p[:, 1], t).max() > 0
    else:
        assert cert.reason == "work limit"
        assert cert.t_fail <= 0.9  # no later than the collision with E2


def test_plan_says_work_limit_and_not_collision():
    res = plan(_fast_scenario(), rng=0, max_attempts=1, n_certify=1, max_generations=3)
    assert not res.success and res.certificate.reason == "work limit"
    assert "collision at" not in res.message
    assert res.message.endswith("(best path: could not prove clearance near t = 0 s with E, "
                                "work limit reached)"), res.message


def test_certificate_messages():
    sc = paper_scenario()
    assert certify(sc, X_PLANNED).message == "certified collision-free (clearance >= 6.3e-05)"
    assert certify(sc, X_ISSUE).message.startswith("collision at t = 0.89")
    grazing = certify(sc, X_PLANNED, min_step=0.1)
    assert grazing.reason == "unresolved"
    assert grazing.message.endswith(", min_step reached")


# --- items 3, 6, 7: robustness in bounded memory, with progress ----------------------------


# robustness(paper_scenario(), X_PLANNED, runs=500, rng=0) per model: the largest maximum, the
# sum of the maxima and the worst run, as they were before the batches were sized by
# obstacles x samples (the paper's 500 runs on five obstacles are still one batch).
PAPER_500 = {
    "constant": (-0.014734316284368299, -17.614881151278983, 334),
    "iid": (-0.010962159638374176, -10.96689984156063, 175),
    "smooth": (-0.013290887499722301, -18.802684896711447, 402),
    "corners": (-0.008702493486462022, -11.896049418251131, 13),
}


@pytest.mark.parametrize("model", sorted(PAPER_500))
def test_the_paper_study_draws_what_it_always_drew(model):
    res = robustness(paper_scenario(), X_PLANNED, runs=500, perturbation=model, rng=0)
    assert (res.maxima.max(), res.maxima.sum(), res.worst_run) == PAPER_500[model]


def test_runs_are_capped_with_a_clear_message():
    assert rb.MAX_RUNS == 10**7
    with pytest.raises(ValueError, match=r"^runs must be at most MAX_RUNS = 1e\+07 \(got "
                                         r"1000000000\): "):
        robustness(paper_scenario(), X_PLANNED, runs=10**9)


@pytest.mark.parametrize("model", ["constant", "corners", "smooth"])
def test_slicing_a_run_in_time_changes_nothing(monkeypatch, model):
    sc = paper_scenario()
    monkeypatch.setattr(rb, "CHUNK_ELEMENTS", 5 * 1001)  # one whole run per batch
    whole = robustness(sc, X_ISSUE, runs=7, perturbation=model, rng=3)
    monkeypatch.setattr(rb, "CHUNK_ELEMENTS", 5 * 300)  # one run per batch, 300 samples at once
    sliced = robustness(sc, X_ISSUE, runs=7, perturbation=model, rng=3)
    for name in ("maxima", "t_max", "envelope_max", "envelope_min", "worst_curve", "curves"):
        np.testing.assert_array_equal(getattr(sliced, name), getattr(whole, name), err_msg=name)
    assert whole.collided_runs == 7


def test_progress_is_reported_after_each_batch(monkeypatch):
    monkeypatch.setattr(rb, "CHUNK_ELEMENTS", 200 * 5 * 1001)  # 200 runs per batch
    calls = []
    robustness(paper_scenario(), X_PLANNED, runs=450, rng=0,
               progress=lambda done, total: calls.append((done, total)))
    assert calls == [(200, 450), (400, 450), (450, 450)]
    calls.clear()
    robustness(Scenario(obstacles=()), X_PLANNED, runs=3, progress=lambda *a: calls.append(a))
    assert calls == [(3, 3)]


def _limit_address_space():
    # 3 GiB of address space: a study that is not bounded fails at once with a MemoryError
    # instead of taking the machine's memory (it took 16 GB on 1000 obstacles).
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))


MEMORY_STUDY = """
import re
import numpy as np
from ellipse_planner.robustness import robustness
from ellipse_planner.scenario import Obstacle, Scenario, Sinusoid

rng = np.random.default_rng(0)
obstacles = tuple(
    Obstacle(f"E{i}", *rng.uniform(0.005, 0.02, 2),
             Sinusoid(rng.uniform(0, 1), ((0.05, rng.uniform(0.5, 2), 0.0),)),
             Sinusoid(rng.uniform(0, 1)), Sinusoid(0.0, ((1.0, 1.0, 0.0),)),
             h=0.01, k=0.01, theta_bound=0.1)
    for i in range(1000))
res = robustness(Scenario(obstacles=obstacles), [0.3, 0.6, 0.9, 0.05, 0.3, 0.7], runs=30,
                 perturbation="iid", rng=0)
# this process's own peak (VmHWM): ru_maxrss would carry the forking pytest worker's across exec
peak_kb = re.search(r"VmHWM:\\s+(\\d+) kB", open("/proc/self/status").read())[1]
print(res.runs, int(peak_kb) * 1024)
"""


def test_robustness_on_1000_obstacles_stays_under_1_gb():
    # Every batch of runs has the same size (two runs of 1000 obstacles x 1001 samples), so
    # 30 runs (15 batches) reach the peak of any number of runs: 250 MiB.  The same 30 runs in
    # one batch, unbounded, peak at about 2.2 GB (69 MB a run).
    proc = subprocess.run([sys.executable, "-c", MEMORY_STUDY], capture_output=True, text=True,
                          timeout=600, preexec_fn=_limit_address_space,
                          env={"PATH": "", "OPENBLAS_NUM_THREADS": "1",
                               "PYTHONPATH": os.environ.get("PYTHONPATH", "")})
    assert proc.returncode == 0, proc.stderr[-2000:]
    runs, peak = map(int, proc.stdout.split())
    assert runs == 30 and peak < 2**30, f"peak RSS {peak / 2**20:.0f} MiB"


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


@pytest.mark.parametrize("call", [
    lambda: certify(None, X_PLANNED), lambda: plan(None), lambda: robustness(None, X_PLANNED),
    lambda: Objective(None), lambda: samples_in_uncertain_set(None, X_PLANNED),
    lambda: certify("paper", X_PLANNED), lambda: plan({"obstacles": ()}),
], ids=["certify", "plan", "robustness", "Objective", "samples", "certify-str", "plan-dict"])
def test_a_missing_scenario_is_a_type_error_naming_it(call):
    with pytest.raises(TypeError, match=r"^scenario must be a Scenario \(got "):
        call()
