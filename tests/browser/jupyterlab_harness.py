"""A throw-away JupyterLab server for the browser tests, and the knobs they share.

Each server runs on 127.0.0.1 on a free port with a random token; its config, data, runtime,
settings and workspace folders live in a temp dir, so no earlier session's tabs, settings or
kernels leak in.  ``running_lab`` stops it (and its kernels) on exit, also on an exception.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "test-artifacts" / "browser"

# Headless Chromium as root on a machine without GPU or outside network; /dev/shm may be small.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]

# JupyterLab 4 reads overrides.json from its app settings dir (not the user settings dir),
# so each server gets its own app settings dir holding this file.
LAB_OVERRIDES = {
    # No "get notified about Jupyter news?" toast over the notebook, no update check.
    "@jupyterlab/apputils-extension:notification": {
        "fetchNews": "false",
        "checkForUpdates": False,
    },
    # Every cell stays attached to the DOM, so the error scan sees all of them.
    "@jupyterlab/notebook-extension:tracker": {"windowingMode": "none"},
    # The server works on copies anyway (copy_notebooks); no autosave keeps even those as
    # they were copied.
    "@jupyterlab/docmanager-extension:plugin": {"autosave": False},
}

SERVER_START_TIMEOUT = 90.0  # [s]
SERVER_STOP_TIMEOUT = 20.0  # [s]


def env_float(name: str, default: float) -> float:
    value = os.environ.get(name)
    if value is None:
        return default
    try:
        return float(value)
    except ValueError:
        raise ValueError(f"{name} must be a number of seconds, got {value!r}") from None


def notebook_dir() -> Path:
    """The notebooks under test: ``ELLIPSE_NOTEBOOK_DIR`` if set, else the repo's notebooks/."""
    path = Path(os.environ.get("ELLIPSE_NOTEBOOK_DIR", REPO / "notebooks")).resolve()
    if not path.is_dir():
        raise ValueError(f"ELLIPSE_NOTEBOOK_DIR must be a folder, got {str(path)!r}")
    return path


def tracked_notebooks() -> dict[str, str]:
    """SHA-256 of every notebook in the repository's ``notebooks/``, by file name."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted((REPO / "notebooks").glob("*.ipynb"))}


def copy_notebooks(src: Path, dst: Path) -> Path:
    """Copy the notebooks of ``src`` (no checkpoints) to ``dst`` and return ``dst``."""
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    return dst


@dataclass
class LabServer:
    url: str
    token: str
    root: Path
    log: Path
    proc: subprocess.Popen

    def lab_url(self, notebook: str) -> str:
        # ?reset: start from an empty workspace with only this notebook open.
        return f"{self.url}/lab/tree/{notebook}?reset&token={self.token}"

    def log_tail(self, n: int = 40) -> str:
        return "\n".join(self.log.read_text(errors="replace").splitlines()[-n:])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_until_up(server: LabServer, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    request = urllib.request.Request(f"{server.url}/api/status",
                                     headers={"Authorization": f"token {server.token}"})
    while time.monotonic() < deadline:
        if server.proc.poll() is not None:
            raise RuntimeError(f"JupyterLab exited with code {server.proc.returncode}:\n"
                               f"{server.log_tail()}")
        try:
            with urllib.request.urlopen(request, timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:  # not listening yet (URLError is an OSError)
            pass
        time.sleep(0.25)
    raise RuntimeError(f"JupyterLab did not answer within {timeout:.0f} s:\n{server.log_tail()}")


def _stop(proc: subprocess.Popen) -> None:
    # SIGTERM lets the server shut its kernels down; then the process group, which is this
    # server's alone (start_new_session), is killed, so no kernel or worker outlives the test.
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(SERVER_STOP_TIMEOUT)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def trust_notebooks(jupyter: str, root: Path, env: dict) -> None:
    """What ``make lab`` does first (its ``trust`` target): ``jupyter trust`` every notebook of
    ``root``, recorded in ``env``'s Jupyter data dir, so that JupyterLab renders the notebooks'
    saved widget state (the slider panels) when they are opened, before anything runs."""
    notebooks = sorted(str(p) for p in root.glob("*.ipynb"))
    if notebooks:
        subprocess.run([jupyter, "trust", *notebooks], env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


@contextlib.contextmanager
def running_lab(workdir: Path, root: Path, trust: bool = True):
    """Start JupyterLab serving ``root`` with all its state under ``workdir``; yield a LabServer.

    With ``trust`` (the default, as ``make lab``), the notebooks are trusted first
    (:func:`trust_notebooks`); without it they are as on a fresh clone, untrusted."""
    jupyter = shutil.which("jupyter", path=str(Path(sys.executable).parent))
    if jupyter is None:
        raise RuntimeError(f"no jupyter next to {sys.executable}: install the dev extra")
    dirs = {name: workdir / "jupyter" / name
            for name in ("config", "data", "runtime", "settings", "workspaces", "app-settings",
                         "ipython")}
    for d in dirs.values():
        d.mkdir(parents=True, exist_ok=True)
    (dirs["app-settings"] / "overrides.json").write_text(json.dumps(LAB_OVERRIDES, indent=2))

    env = dict(os.environ)
    env.update(
        JUPYTER_CONFIG_DIR=str(dirs["config"]),
        JUPYTER_DATA_DIR=str(dirs["data"]),
        JUPYTER_RUNTIME_DIR=str(dirs["runtime"]),
        JUPYTERLAB_SETTINGS_DIR=str(dirs["settings"]),
        JUPYTERLAB_WORKSPACES_DIR=str(dirs["workspaces"]),
        IPYTHONDIR=str(dirs["ipython"]),  # no startup scripts or profiles from ~/.ipython
        JUPYTER_PLATFORM_DIRS="1",
    )
    # The Makefile exports MPLBACKEND=Agg for headless runs; a kernel inheriting it draws
    # nothing in the browser, so the kernel gets its usual inline backend, as in a plain
    # `jupyter lab`.
    env.pop("MPLBACKEND", None)
    if trust:
        trust_notebooks(jupyter, root, env)

    port, token = _free_port(), secrets.token_hex(24)
    log = workdir / "jupyterlab.log"
    cmd = [
        jupyter, "lab",
        "--no-browser",
        "--ip=127.0.0.1",
        f"--port={port}",
        "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={root}",
        f"--LabApp.app_settings_dir={dirs['app-settings']}",
    ]
    if os.geteuid() == 0:
        cmd.append("--allow-root")  # JupyterLab refuses to run as root otherwise
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
    server = LabServer(url=f"http://127.0.0.1:{port}", token=token, root=root, log=log,
                       proc=proc)
    try:
        _wait_until_up(server, SERVER_START_TIMEOUT)
        yield server
    finally:
        _stop(proc)
