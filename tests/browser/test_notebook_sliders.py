"""The notebooks' slider panels, end to end in JupyterLab as a user drives them.

For each notebook: open a copy of it in a fresh JupyterLab, Run All, wait for the kernel to
go idle, check that no cell shows an error; then for every ``ipywidgets.interactive`` panel
(the ``widget-interact`` box the package's slider factories return): check that it shows a
figure after Run All (each notebook puts its panels back at their defaults, with a figure,
after its headless check), move the first slider with the keyboard, press Run where the panel
has one, wait until the kernel is idle and the figure has stopped changing, and assert that
the figure's image data changed.  Screenshots of each panel after Run All (``-before``) and
after the slider moved (``-after``) go to ``test-artifacts/browser/``.  The last test checks
that the tracked notebooks are byte for byte as they were before the first.

Knobs (environment): ``ELLIPSE_BROWSER_TESTS=1`` runs these tests (``make test-browser``
sets it); ``ELLIPSE_NOTEBOOK_DIR`` points them at another folder of notebooks (e.g. a copy
with a deliberately broken panel); ``ELLIPSE_BROWSER_RUN_ALL_TIMEOUT`` and
``ELLIPSE_BROWSER_CALLBACK_TIMEOUT`` (seconds) bound Run All and one slider callback.
"""

from __future__ import annotations

import hashlib
import os
import re
import time

import pytest
from jupyterlab_harness import ARTIFACTS, env_float, notebook_dir, tracked_notebooks

pytestmark = pytest.mark.skipif(
    os.environ.get("ELLIPSE_BROWSER_TESTS") != "1",
    reason="browser end-to-end test: run `make test-browser` (sets ELLIPSE_BROWSER_TESTS=1)",
)

# The notebooks the workbook promises, each with at least one slider panel; any other
# notebook in the folder is tested too (and skipped if it has no panel).
NOTEBOOKS = [
    "01_derivation_check.ipynb",
    "02_box_monte_carlo.ipynb",
    "03_ga_tuning.ipynb",
    "04_robustness_500.ipynb",
    "05_beyond_the_box.ipynb",
    "06_richer_paths_vs_sampling.ipynb",
]

RUN_ALL_TIMEOUT = env_float("ELLIPSE_BROWSER_RUN_ALL_TIMEOUT", 1200.0)  # [s]
CALLBACK_TIMEOUT = env_float("ELLIPSE_BROWSER_CALLBACK_TIMEOUT", 300.0)  # [s]
PAGE_TIMEOUT = 120.0  # [s] JupyterLab loaded and the kernel started
STABLE = 2.0  # [s] kernel idle and figure unchanged this long = the redraws are over
POLL = 0.25  # [s]
KEY_PRESSES = 3

PANEL = ".jp-NotebookPanel:not(.lm-mod-hidden)"
INTERACT = ".widget-interact"

# Reads the visible notebook's state in one round trip: kernel status, the code cells'
# prompts ("[3]:", "[*]:", "[ ]:") and the outputs that show an error.
STATE_JS = r"""
(panel) => {
  const indicator = panel.querySelector('.jp-Notebook-ExecutionIndicator');
  const kernel = panel.querySelector('.jp-KernelName');
  const dialog = document.querySelector('.jp-Dialog');
  const prompts = [...panel.querySelectorAll('.jp-CodeCell .jp-InputArea-prompt')]
    .map(p => p.textContent.trim());
  const errors = [];
  for (const out of panel.querySelectorAll('.jp-OutputArea-output')) {
    const text = out.textContent || '';
    const stderr = out.getAttribute('data-mime-type') === 'application/vnd.jupyter.stderr';
    if (text.includes('Traceback') || text.includes('Error displaying widget')
        || (stderr && /Error/.test(text))) {
      errors.push(text.slice(0, 2000));
    }
  }
  return {status: indicator ? indicator.getAttribute('data-status') : null,
          kernel: kernel ? kernel.textContent.trim() : '',
          dialog: dialog ? dialog.textContent.trim() : null, prompts, errors};
}
"""


@pytest.fixture(scope="module", autouse=True)
def tracked_before():
    """The tracked notebooks' hashes before the first browser test of the session."""
    return tracked_notebooks()


def _cases():
    names = set(NOTEBOOKS) | {p.name for p in notebook_dir().glob("*.ipynb")}
    return sorted(names)


def _digest(src: str | None) -> str | None:
    return None if src is None else hashlib.sha256(src.encode()).hexdigest()[:16]


class Notebook:
    """The visible notebook panel of a JupyterLab page."""

    def __init__(self, page, name: str):
        self.page, self.name = page, name
        self.stem = name.removesuffix(".ipynb")
        self.panel = page.locator(PANEL)

    def state(self) -> dict:
        st = self.panel.evaluate(STATE_JS)
        if st["dialog"] is not None:  # e.g. "Select Kernel": nothing runs until it is answered
            pytest.fail(f"{self.name}: JupyterLab shows a dialog: {st['dialog']!r}")
        return st

    def wait_kernel_idle(self, timeout: float) -> None:
        # The indicator reads "idle" while the session is still "No Kernel", so wait for the
        # kernel's name as well.
        deadline = time.monotonic() + timeout
        while True:
            st = self.state()
            if st["status"] == "idle" and st["kernel"] not in ("", "No Kernel"):
                return
            if time.monotonic() > deadline:
                pytest.fail(f"{self.name}: no idle kernel after {timeout:.0f} s "
                            f"(kernel {st['kernel']!r}, status {st['status']!r})")
            time.sleep(POLL)

    def run_all(self) -> float:
        """Run > Run All Cells from the menu; return the seconds until every cell has run."""
        start = time.monotonic()
        self.page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(r"^Run$")).click()
        self.page.locator(".lm-Menu-itemLabel",
                          has_text=re.compile(r"^Run All Cells$")).click()
        while True:  # started: cells queued ([*]) or the kernel busy
            st = self.state()
            if st["status"] != "idle" or "[*]:" in st["prompts"]:
                break
            if time.monotonic() - start > PAGE_TIMEOUT:
                pytest.fail(f"{self.name}: Run All Cells did not start any cell")
            time.sleep(POLL / 5)
        deadline = start + RUN_ALL_TIMEOUT
        # Queued cells show [*] at once; the run is over when none does and the kernel has
        # stayed idle for a moment (it is briefly idle between two cells).
        quiet_since = None
        while True:
            st = self.state()
            done = st["status"] == "idle" and "[*]:" not in st["prompts"]
            now = time.monotonic()
            if not done:
                quiet_since = None
            elif quiet_since is None:
                quiet_since = now
            elif now - quiet_since >= STABLE:
                break
            if now > deadline:
                pytest.fail(f"{self.name}: Run All not finished after {RUN_ALL_TIMEOUT:.0f} s "
                            f"(kernel {st['status']!r}, {st['prompts'].count('[*]:')} cells "
                            "still queued); raise ELLIPSE_BROWSER_RUN_ALL_TIMEOUT?")
            time.sleep(POLL)
        return time.monotonic() - start

    def assert_no_errors(self, when: str) -> None:
        st = self.state()
        assert not st["errors"], (f"{self.name}: a cell shows an error {when}:\n"
                                  + "\n---\n".join(st["errors"]))
        not_run = [i for i, p in enumerate(st["prompts"]) if not re.fullmatch(r"\[\d+\]:", p)]
        assert not not_run, (f"{self.name}: code cells {not_run} (0-based among code cells) "
                             f"did not run {when}: prompts {[st['prompts'][i] for i in not_run]}")


class Panel:
    """One ``ipywidgets.interactive`` panel: its sliders, Run button and figure."""

    def __init__(self, nb: Notebook, index: int):
        self.nb, self.index = nb, index
        self.root = nb.panel.locator(INTERACT).nth(index)
        self.label = f"{nb.stem}-panel{index}"
        self.run_button = self.root.locator("button.widget-button",
                                            has_text=re.compile(r"^\s*Run\s*$"))

    @property
    def manual(self) -> bool:
        return self.run_button.count() > 0

    def image_src(self) -> str | None:
        return self.root.evaluate(
            "(el) => { const img = el.querySelector('img'); return img ? img.src : null; }")

    def settle(self, what: str) -> str | None:
        """Wait until the kernel is idle and the figure unchanged for STABLE s; return its src."""
        start = time.monotonic()
        last, since = object(), start
        while True:
            now = time.monotonic()
            src = self.image_src()
            idle = self.nb.state()["status"] == "idle"
            if src != last or not idle:
                last, since = src, now
            elif now - since >= STABLE:
                return src
            if now - start > CALLBACK_TIMEOUT:
                pytest.fail(f"{self.label}: still redrawing {CALLBACK_TIMEOUT:.0f} s after "
                            f"{what}; raise ELLIPSE_BROWSER_CALLBACK_TIMEOUT?")
            time.sleep(POLL)

    def press_run(self) -> str | None:
        self.run_button.first.click()
        return self.settle("pressing Run")

    def move_first_slider(self) -> tuple[str, str, str]:
        sliders = self.root.locator(".widget-slider")
        assert sliders.count() > 0, f"{self.label}: the panel has no slider"
        slider = sliders.first
        description = slider.locator(".widget-label").first.inner_text().strip()
        readout = slider.locator(".widget-readout").first
        handle = slider.locator(".noUi-handle").first
        before = readout.inner_text().strip()
        handle.focus()
        for key in ("ArrowRight", "ArrowLeft"):  # ArrowLeft if it starts at its maximum
            for _ in range(KEY_PRESSES):
                handle.press(key)
            after = readout.inner_text().strip()
            if after != before:
                break
        assert after != before, (f"{self.label}: slider {description!r} did not move from "
                                 f"{before} with the arrow keys")
        return description, before, after

    def screenshot(self, suffix: str) -> None:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        self.root.scroll_into_view_if_needed()
        self.root.screenshot(path=str(ARTIFACTS / f"{self.label}-{suffix}.png"))


@pytest.mark.parametrize("name", _cases(), ids=lambda n: n.removesuffix(".ipynb"))
def test_sliders_redraw_in_jupyterlab(name, lab_server, page):
    if not (lab_server.root / name).exists():
        pytest.skip(f"{name} does not exist yet in {lab_server.root}")
    page_errors: list[str] = []
    page.on("pageerror", lambda exc: page_errors.append(str(exc)))
    page.set_default_timeout(PAGE_TIMEOUT * 1000)

    t0 = time.monotonic()
    page.goto(lab_server.lab_url(name))
    nb = Notebook(page, name)
    nb.panel.locator(".jp-Notebook").wait_for(state="visible")
    nb.wait_kernel_idle(PAGE_TIMEOUT)
    t_open = time.monotonic() - t0

    t_run = nb.run_all()
    nb.assert_no_errors("after Run All")

    n_panels = nb.panel.locator(INTERACT).count()
    if n_panels == 0 and name not in NOTEBOOKS:
        pytest.skip(f"{name}: ran without errors, but has no slider panel to move")
    assert n_panels > 0, f"{name}: no ipywidgets.interactive panel after Run All"
    timings = []
    for index in range(n_panels):
        t1 = time.monotonic()
        panel = Panel(nb, index)
        before = panel.settle("Run All")
        assert before is not None, (
            f"{panel.label}: the panel shows no figure after Run All (manual={panel.manual}): "
            "after its headless check a notebook must put the panel back at its defaults "
            f"with a figure (viz.panels.reset_panel); browser errors: {page_errors}")
        panel.screenshot("before")

        description, v0, v1 = panel.move_first_slider()
        after = panel.press_run() if panel.manual else panel.settle(f"moving {description!r}")
        panel.screenshot("after")
        assert after is not None, f"{panel.label}: the figure vanished after moving {description!r}"
        digest_before, digest_after = _digest(before), _digest(after)
        assert digest_after != digest_before, (
            f"{panel.label}: moving {description!r} from {v0} to {v1}"
            + (" and pressing Run" if panel.manual else "")
            + f" left the figure unchanged (image {digest_before}): is the callback dead?")
        nb.assert_no_errors(f"after moving {description!r} in panel {index}")
        timings.append(f"panel {index} ({'Run button' if panel.manual else 'live'}, "
                       f"{description!r} {v0} -> {v1}): {time.monotonic() - t1:.1f} s")

    print(f"{name}: opened in {t_open:.1f} s, Run All {t_run:.1f} s; " + "; ".join(timings))
    if page_errors:
        print(f"{name}: JavaScript errors in the page (not failing the test): {page_errors}")


# Reads, for each slider panel the saved widget state renders, its sliders and whether it shows
# an image; and the text of outputs that show a widget's plain-text stand-in instead.
OPENED_JS = r"""
(panel) => ({
  panels: [...panel.querySelectorAll('.widget-interact')].map(el => ({
    sliders: el.querySelectorAll('.widget-slider').length,
    image: !!el.querySelector('img[src^="data:image"]')})),
  standIns: [...panel.querySelectorAll('.jp-OutputArea-output')]
    .map(o => o.textContent || '').filter(t => /^\s*interactive\(children=/.test(t))
    .map(t => t.slice(0, 120))})
"""


def _open_without_running(page, server, name):
    """Open ``name`` and wait until its saved outputs are rendered; run nothing."""
    page.set_default_timeout(PAGE_TIMEOUT * 1000)
    page.goto(server.lab_url(name))
    nb = Notebook(page, name)
    nb.panel.locator(".jp-Notebook").wait_for(state="visible")
    nb.wait_kernel_idle(PAGE_TIMEOUT)  # the widget manager renders once the kernel is up
    deadline = time.monotonic() + PAGE_TIMEOUT
    while True:
        seen = nb.panel.evaluate(OPENED_JS)
        if (seen["panels"] and all(p["sliders"] and p["image"] for p in seen["panels"])) \
                or time.monotonic() > deadline:
            return nb, seen
        time.sleep(POLL)


@pytest.mark.parametrize("name", _cases(), ids=lambda n: n.removesuffix(".ipynb"))
def test_panels_show_on_first_open(name, lab_server, page):
    """Opened with ``make lab``'s set-up (the notebooks trusted) and not run, every slider panel
    shows its sliders and its figure, from the notebook's saved widget state."""
    if not (lab_server.root / name).exists():
        pytest.skip(f"{name} does not exist yet in {lab_server.root}")
    nb, seen = _open_without_running(page, lab_server, name)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{nb.stem}-first-open.png"))
    if not seen["panels"] and not seen["standIns"] and name not in NOTEBOOKS:
        pytest.skip(f"{name} has no slider panel")
    assert not seen["standIns"], (f"{name}: opened, a panel shows as text, not as widgets: "
                                  f"{seen['standIns']}")
    assert seen["panels"], f"{name}: opened, no slider panel is rendered"
    for i, p in enumerate(seen["panels"]):
        assert p["sliders"] > 0, f"{name}: panel {i} shows no slider on first open"
        assert p["image"], f"{name}: panel {i} shows no figure on first open"
    print(f"{name}: on first open, {len(seen['panels'])} panels with sliders and a figure")


def test_untrusted_notebook_shows_text_instead(untrusted_lab_server, page):
    """The control: the same notebook left untrusted (a fresh clone opened without ``make
    lab``) shows the panel as text, which is why ``make lab`` trusts the notebooks."""
    name = NOTEBOOKS[0]
    nb, seen = _open_without_running(page, untrusted_lab_server, name)
    assert not seen["panels"], f"{name}: an untrusted notebook rendered its widgets"
    assert seen["standIns"], f"{name}: an untrusted notebook shows no text stand-in either"


def test_tracked_notebooks_untouched(tracked_before):
    """JupyterLab ran copies: the repository's notebooks are byte-identical to before."""
    after = tracked_notebooks()
    changed = sorted(name for name in set(tracked_before) | set(after)
                     if tracked_before.get(name) != after.get(name))
    assert not changed, (f"the browser tests changed tracked notebooks {changed}: they must "
                         "run on copies (tests/browser/conftest.py, lab_server)")
