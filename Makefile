# Set-up on demand: every target creates .venv from environment.lock on first use.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
export MPLBACKEND ?= Agg
# JupyterLab refuses to run as root unless told it may.
ROOT_FLAG := $(if $(filter 0,$(shell id -u)),--allow-root,)
SUDO      := $(if $(filter 0,$(shell id -u)),,sudo)

.PHONY: test test-browser figures lab trust refresh bench lock clean

$(STAMP): environment.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --require-hashes -r environment.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# Two pytest-xdist workers; --dist loadscope keeps each notebook's cells (and each test
# module) on one worker, so a notebook runs top to bottom in one kernel.  JOBS=0: one process.
# Bytecode is cached (Python's default, whatever PYTHONDONTWRITEBYTECODE says outside): the
# run starts a hundred Python processes (kernels, workers, the CLI's tests), and each would
# otherwise compile the package again (0.2-0.4 s each).  __pycache__/ is ignored by git.
JOBS ?= 2
test: $(STAMP)
	PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest tests notebooks --nbval-lax -p no:cacheprovider \
	    -n $(JOBS) $(if $(filter 0,$(JOBS)),,--dist loadscope)

# The notebooks' sliders in JupyterLab, driven by Playwright in Debian's headless Chromium
# (tests/browser; screenshots in test-artifacts/browser/). Installs Chromium when it is missing.
test-browser: $(STAMP)
	@command -v chromium >/dev/null || { \
	    echo "chromium not found: installing Debian's chromium and chromium-driver with apt-get"; \
	    $(SUDO) apt-get update && $(SUDO) apt-get install -y chromium chromium-driver; }
	ELLIPSE_BROWSER_TESTS=1 $(BIN)/python -m pytest tests/browser -s -p no:cacheprovider

figures: $(STAMP)
	$(BIN)/python -m ellipse_planner figures --out figures --readme README.md

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_objective.py
	$(BIN)/python benchmarks/compare_optimizers.py
	$(BIN)/python benchmarks/bench_ga_factors.py
	$(BIN)/python benchmarks/bench_safe_sets.py
	$(BIN)/python benchmarks/bench_beyond_box.py
	$(BIN)/python benchmarks/bench_ompl.py
	$(BIN)/python benchmarks/bench_scaling.py
	$(BIN)/python benchmarks/bench_panel_grid.py
	$(BIN)/python benchmarks/bench_prediction.py
	$(BIN)/python benchmarks/bench_crowd.py

# A fresh clone's notebooks are untrusted, and JupyterLab then shows a slider panel's saved
# state as text ("interactive(children=(FloatSlider(...") until the notebook is run: trust
# the tracked notebooks (a signature in Jupyter's own database; the files stay as they are).
trust: $(STAMP)
	$(BIN)/jupyter trust notebooks/*.ipynb

# Re-execute the notebooks in place, one fresh kernel at a time, with the inline backend
# (NB=notebooks/05_beyond_the_box.ipynb for one), write the run times that their prose and the
# README state from the stored cells' timings, and trust them (ellipse_planner.viz.refresh).
NB ?= notebooks/*.ipynb
refresh: $(STAMP)
	$(BIN)/python -m ellipse_planner.viz.refresh $(NB) --stamp notebooks/*.ipynb --readme README.md
	$(BIN)/jupyter trust notebooks/*.ipynb

# Without MPLBACKEND, so that the kernels draw inline (the Agg default above is for headless runs).
lab: trust
	env -u MPLBACKEND $(BIN)/jupyter lab --ip=127.0.0.1 --no-browser $(ROOT_FLAG) notebooks

# Regenerate environment.lock (needs the package index); uv lives in its own venv.
lock:
	test -x .venv-lock/bin/uv || ($(PYTHON) -m venv .venv-lock && .venv-lock/bin/pip install --quiet uv)
	.venv-lock/bin/uv pip compile pyproject.toml --extra dev --extra bench --extra browser --extra cluster \
	    --generate-hashes \
	    --python-version 3.11 --python-platform x86_64-manylinux_2_28 \
	    --no-header --output-file environment.lock
	sed -i '1i # Exact pins with hashes for CPython 3.11, Linux x86_64. Regenerate: make lock' environment.lock

clean:
	rm -rf $(VENV) .venv-lock
