"""Fixtures for the end-to-end slider tests: a JupyterLab server per test, one Chromium.

The browser is Debian's Chromium found on PATH (``playwright install`` would download a
browser build, which this machine cannot fetch).  Run through ``make test-browser``, which
sets ``ELLIPSE_BROWSER_TESTS=1``; under plain ``make test`` the tests here are skipped.
"""

from __future__ import annotations

import shutil

import pytest
from jupyterlab_harness import ARTIFACTS, CHROMIUM_ARGS, copy_notebooks, notebook_dir, running_lab


@pytest.fixture
def lab_server(tmp_path, request):
    """A JupyterLab on trusted copies of the notebooks, as ``make lab`` sets it up."""
    yield from _lab_server(tmp_path, request, trust=True)


@pytest.fixture
def untrusted_lab_server(tmp_path, request):
    """As ``lab_server``, but the copies are left untrusted, as on a fresh clone without
    ``make lab``."""
    yield from _lab_server(tmp_path, request, trust=False)


def _lab_server(tmp_path, request, trust):
    """A JupyterLab serving a copy of the notebook folder, isolated in ``tmp_path``, stopped
    afterwards.

    The copy is what JupyterLab opens, runs and may save (autosave is off as well), so the
    tracked notebooks are never rewritten half-run; ``test_tracked_notebooks_untouched``
    checks it.  Notebook 06 finds ``benchmarks/results_ompl.json`` next to the installed
    package's source, so the copy needs nothing else."""
    root = copy_notebooks(notebook_dir(), tmp_path / "notebooks")
    try:
        with running_lab(tmp_path, root, trust=trust) as server:
            yield server
    finally:
        log = tmp_path / "jupyterlab.log"
        if log.exists():  # kept next to the screenshots for a post-mortem
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(log, ARTIFACTS / f"{_safe(request.node.name)}-jupyterlab.log")


@pytest.fixture(scope="session")
def chromium():
    """Debian's headless Chromium, launched once for the session through Playwright."""
    sync_api = pytest.importorskip("playwright.sync_api",
                                   reason="playwright missing: install the browser extra")
    executable = shutil.which("chromium")
    if executable is None:
        pytest.fail("chromium not on PATH: `make test-browser` installs it "
                    "(apt-get install chromium chromium-driver)")
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=executable, headless=True,
                                     args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


@pytest.fixture
def page(chromium, request):
    """A fresh browser context (no cookies, no storage) and page per test."""
    context = chromium.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    try:
        yield page
    finally:
        report = getattr(request.node, "rep_call", None)
        if report is not None and report.failed:
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            path = ARTIFACTS / f"{_safe(request.node.name)}-failure.png"
            try:
                page.screenshot(path=str(path), full_page=True)
            except Exception as exc:  # a screenshot must not hide the test's own failure
                print(f"could not save {path}: {exc}")
        context.close()


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    # Lets the page fixture's teardown know whether the test body failed.
    report = yield
    setattr(item, f"rep_{report.when}", report)
    return report
