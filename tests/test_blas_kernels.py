"""The same printed numbers under every OpenBLAS kernel (issue 18, item 2).

numpy's and scipy's OpenBLAS pick a kernel by CPU; ``OPENBLAS_CORETYPE`` forces one, so one
machine can show what another would print.  Each kernel runs in its own process (the variable
is read when OpenBLAS loads).  Prescott, Sandybridge and Haswell run on every x86-64 CPU this
project supports (SSE3, AVX, AVX2 + FMA); SkylakeX is added where the CPU has AVX-512.

The paper's plan is built on the GA and must agree bit for bit.  The smooth planner
(``BSplinePath`` with the lattice seed and the local refinement) must agree to the digits the
notebooks print (lengths to 4, arrival times to 2), and, since every product on its path is
computed in a fixed order (:mod:`ellipse_planner.fixed_order`), its parameters agree bit for
bit too.  Two more processes run with numpy's SIMD dispatch limited
(``NPY_DISABLE_CPU_FEATURES``): without its AVX2 level, and with the baseline only.
"""

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(sys.platform != "linux" or os.uname().machine != "x86_64",
                                reason="OpenBLAS core types are x86-64 names")

KERNELS = ["Prescott", "Sandybridge", "Haswell"]
if "avx512f" in open("/proc/cpuinfo").read():
    KERNELS.append("SkylakeX")
# numpy's own SIMD levels (default OpenBLAS kernel): name -> NPY_DISABLE_CPU_FEATURES
SIMD = {"numpy without X86_V3": "X86_V3",
        "numpy baseline only": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"}

SCRIPT = """
import json, sys
from numpy._core._multiarray_umath import __cpu_features__
from ellipse_planner import bspline_path, paper_scenario, plan
sc = paper_scenario()
out = {"paper_fun": plan(sc, rng=0).fun.hex(),
       "simd": sorted(k for k in ("X86_V3", "X86_V4", "AVX512_ICL", "AVX512_SPR")
                      if __cpu_features__.get(k))}
if sys.argv[1] == "smooth":
    for name, opts in (("quadratic-6", dict(order=3, control_points=6)),
                       ("cubic-7", dict(order=4, control_points=7))):
        for seed in (0, 1):
            r = plan(sc, rng=seed, path=bspline_path(sc, **opts), v_max=1.5)
            out[f"{name} seed {seed}"] = [f"{r.path_length:.4f}", f"{r.t_goal:.2f}",
                                          bool(r.certified), r.x.tobytes().hex()]
print(json.dumps(out))
"""


def _run_all(what):
    """One process per kernel and per SIMD setting, all at once; each one's printed values."""
    envs = {k: dict(os.environ, OPENBLAS_CORETYPE=k, OPENBLAS_VERBOSE="2") for k in KERNELS}
    envs.update({name: dict(os.environ, NPY_DISABLE_CPU_FEATURES=off)
                 for name, off in SIMD.items()})
    procs = {k: subprocess.Popen([sys.executable, "-c", SCRIPT, what], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, env=env)
             for k, env in envs.items()}
    out = {}
    for kernel, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=900)
        assert proc.returncode == 0, stderr[-2000:]
        if kernel in KERNELS:
            # OPENBLAS_VERBOSE=2 makes OpenBLAS say which kernel it loaded ("Core: ...";
            # Prescott's is called Katmai) and "Core not found" when it ignores the name.
            assert "Core: " in stderr and "not found" not in stderr, (kernel, stderr[-2000:])
        out[kernel] = json.loads(stdout.strip().splitlines()[-1])
        if kernel in SIMD:  # numpy really dispatches without those levels
            assert not set(out[kernel]["simd"]) & set(SIMD[kernel].split()), out[kernel]
    return out


@pytest.fixture(scope="module")
def smooth_runs():
    return _run_all("smooth")


def test_the_papers_plan_is_bit_for_bit_the_same_under_every_kernel(smooth_runs):
    funs = {k: float.fromhex(r["paper_fun"]) for k, r in smooth_runs.items()}
    assert set(funs.values()) == {2.6842661904842413}, funs


def test_the_smooth_planner_prints_the_same_under_every_kernel(smooth_runs):
    first = smooth_runs[KERNELS[0]]
    plans = [k for k in first if k not in ("paper_fun", "simd")]
    assert len(plans) == 4 and all(first[k][2] for k in plans)
    for kernel, runs in smooth_runs.items():
        for key in plans:  # the printed length and arrival, certified, the parameters' bits
            assert runs[key] == first[key], (kernel, key, runs[key], KERNELS[0], first[key])
