"""Re-execute the notebooks in place, as ``make refresh`` does, one kernel at a time.

Each notebook runs top to bottom in a fresh kernel (nbclient, the engine of ``jupyter
nbconvert --execute``) with the inline backend, its widget state and each cell's timing stored;
then :func:`~ellipse_planner.viz.durations.stamp` writes the run times the prose and the
README state.  A notebook is written only when every cell ran.

Two things this does that a plain ``nbconvert --execute`` loop does not:

- **No lost reply.** nbclient waits for a cell's reply with one blocking ``get_msg`` on the
  kernel's channels, and in cells that drive ipywidgets that wait can miss a reply that has
  arrived (jupyter/nbclient#312, jupyter/nbconvert#2029: the kernel is idle, the cell done,
  and the run hangs until its timeout).  Here each wait is a loop of short waits.
- **One kernel at a time,** and a progress line per cell on stderr: two kernels started at
  once over TCP can pick the same ports and read each other's messages.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from queue import Empty

__all__ = ["execute_notebook", "main"]

POLL = 1.0  # [s] one short wait for a kernel message
CELL_TIMEOUT = 1800  # [s] a cell that runs longer fails the refresh


def _polling(get_msg):
    """``get_msg(timeout=...)`` as a loop of waits of at most :data:`POLL` seconds."""

    async def poll(timeout=None, **kwargs):
        deadline = None if timeout is None else time.monotonic() + float(timeout)
        while True:
            step = POLL if deadline is None else max(0.0, min(POLL, deadline - time.monotonic()))
            try:
                return await get_msg(timeout=step, **kwargs)
            except Empty:
                if deadline is not None and time.monotonic() >= deadline:
                    raise

    return poll


def execute_notebook(path, *, timeout=CELL_TIMEOUT, log=None):
    """Run the notebook ``path`` in a fresh kernel (its folder as the working directory) and
    write it back with its outputs, widget state and cell timings.  Returns the seconds it
    took.  A cell's error raises nbclient's ``CellExecutionError`` and writes nothing."""
    import nbformat
    from nbclient import NotebookClient

    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    n_code = sum(c.cell_type == "code" for c in nb.cells)

    class Client(NotebookClient):
        async def async_start_new_kernel_client(self):
            kc = await super().async_start_new_kernel_client()
            kc.shell_channel.get_msg = _polling(kc.shell_channel.get_msg)
            kc.iopub_channel.get_msg = _polling(kc.iopub_channel.get_msg)
            return kc

        async def async_execute_cell(self, cell, cell_index, *args, **kwargs):
            t0 = time.perf_counter()
            out = await super().async_execute_cell(cell, cell_index, *args, **kwargs)
            if cell.cell_type == "code":
                log(f"{path.name}: cell {cell_index} ({cell.get('execution_count')}/{n_code}) "
                    f"in {time.perf_counter() - t0:.1f} s")
            return out

    t0 = time.perf_counter()
    env_backend = os.environ.pop("MPLBACKEND", None)  # the kernels draw inline
    try:
        Client(nb, timeout=timeout, kernel_name="python3", store_widget_state=True,
               record_timing=True, resources={"metadata": {"path": str(path.parent)}}).execute()
    finally:
        if env_backend is not None:
            os.environ["MPLBACKEND"] = env_backend
    nbformat.write(nb, path)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m ellipse_planner.viz.refresh",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("notebooks", nargs="+", help="notebooks to re-execute in place")
    ap.add_argument("--readme", help="also stamp this README's notebook table")
    ap.add_argument("--stamp", nargs="*", default=None,
                    help="the notebooks whose stated run times to stamp (default: those run)")
    args = ap.parse_args(argv)
    from .durations import stamp

    for nb in args.notebooks:
        print(f"{nb}: running", file=sys.stderr, flush=True)
        seconds = execute_notebook(nb)
        print(f"{nb}: ran in {seconds:.0f} s", file=sys.stderr, flush=True)
    for where, old, new in stamp(args.stamp or args.notebooks, args.readme):
        print(f"{where}: {old!r} -> {new!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
