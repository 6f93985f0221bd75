"""Progress of the notebooks' long loops (plans, seeds, Monte Carlo studies).

In a Jupyter kernel with ipywidgets a bar counts the steps while the cell runs; when the
loop ends the bar is replaced by one plain-text line ("60 plans in 34.1 s"), so the saved
notebook, nbval and the repository page show that line and no widget.  Anywhere else
(a script, the command line, no ipywidgets) only that final line is printed.

:class:`Progress` is the counter (``update(n)``, as a ``tqdm`` bar has, so the study helpers
that take ``progress=`` accept either); :func:`progress` wraps an iterable with one, and
:func:`run_tasks` calls a list of tasks (in a loop or on an executor) with one.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import as_completed

__all__ = ["Progress", "progress", "run_tasks"]

_MODES = ("auto", "widget", "text")


def _in_kernel() -> bool:
    """True inside a Jupyter kernel (where a widget can be displayed)."""
    shell = sys.modules.get("IPython")
    if shell is None:
        return False
    ip = shell.get_ipython()
    return ip is not None and getattr(ip, "kernel", None) is not None


class _Line:
    """A display object whose only representation is one line of plain text."""

    def __init__(self, text):
        self.text = text

    def __repr__(self):
        return self.text


class Progress:
    """Count ``total`` steps of a loop; show a bar meanwhile and one text line at the end.

    Parameters
    ----------
    total : int
        Number of steps (>= 0).
    desc : str
        What is counted, plural ("plans", "seeds", "studies"); starts the final line.
    mode : {"auto", "widget", "text"}
        ``"widget"``: an ipywidgets bar, replaced by the final line when done; ``"text"``:
        only the final line, printed; ``"auto"``: a widget inside a Jupyter kernel with
        ipywidgets, else text.
    file : file-like, optional
        Where text mode prints (default ``sys.stdout``).

    Use as a context manager (the final line is written on exit, also after an exception:
    then it says where the loop stopped) or call :meth:`close`.

    >>> with Progress(3, "plans", mode="text") as bar:
    ...     for _ in range(3):
    ...         bar.update()       # doctest: +ELLIPSIS
    3 plans in ... s
    """

    def __init__(self, total, desc="steps", *, mode="auto", file=None):
        total = int(total)
        if total < 0:
            raise ValueError(f"total must be >= 0 (got {total})")
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES} (got {mode!r})")
        self.total, self.desc, self.n = total, str(desc), 0
        self.file = file
        self.closed = False
        self._t0 = time.perf_counter()
        self._bar = self._label = self._handle = None
        if mode == "widget" or (mode == "auto" and _in_kernel()):
            self._open_widget(required=mode == "widget")

    def _open_widget(self, required):
        try:
            import ipywidgets as w
            from IPython.display import display
        except ImportError:
            if required:
                raise
            return
        self._bar = w.IntProgress(value=0, min=0, max=max(self.total, 1),
                                  layout=w.Layout(width="320px"))
        self._label = w.Label(self._status())
        self._handle = display(w.HBox([self._bar, self._label]), display_id=True)

    @property
    def seconds(self) -> float:
        """Seconds since the counter was made."""
        return time.perf_counter() - self._t0

    def _status(self):
        return f"{self.desc}: {self.n}/{self.total}, {self.seconds:.0f} s"

    def update(self, n=1):
        """Count ``n`` more steps done."""
        if self.closed:
            raise ValueError(f"Progress({self.desc!r}) is closed")
        self.n += int(n)
        if self._bar is not None:
            self._bar.value = min(self.n, self._bar.max)
            self._label.value = self._status()

    def final_line(self) -> str:
        """``"60 plans in 34.1 s"``, or ``"plans: stopped at 3/60 after 2.0 s"``."""
        if self.n >= self.total:
            return f"{self.n} {self.desc} in {self.seconds:.1f} s"
        return f"{self.desc}: stopped at {self.n}/{self.total} after {self.seconds:.1f} s"

    def close(self):
        """Replace the bar by the final line (or print it); a second call does nothing."""
        if self.closed:
            return
        self.closed = True
        line = self.final_line()
        if self._handle is not None:
            self._handle.update(_Line(line))
            for widget in (self._bar, self._label):
                widget.close()
        else:
            print(line, file=self.file or sys.stdout, flush=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def progress(iterable, desc="steps", *, total=None, mode="auto", file=None):
    """Yield the items of ``iterable`` while a :class:`Progress` counts them.

    ``total`` defaults to ``len(iterable)``.

    >>> [x for x in progress(range(2), "seeds", mode="text")]  # doctest: +ELLIPSIS
    2 seeds in ... s
    [0, 1]
    """
    if total is None:
        try:
            total = len(iterable)
        except TypeError:
            raise TypeError("total must be given for an iterable without len()") from None
    with Progress(total, desc, mode=mode, file=file) as bar:
        for item in iterable:
            yield item
            bar.update()


def run_tasks(tasks, desc="tasks", *, executor=None, mode="auto", file=None):
    """``[task() for task in tasks]`` while a :class:`Progress` counts the finished ones.

    Parameters
    ----------
    tasks : sequence of callables without arguments
        E.g. ``functools.partial(robustness, scenario, x, runs=500, rng=0)``; on a process
        pool each must pickle (a module-level function with picklable arguments does).
    desc, mode, file
        As for :class:`Progress`.
    executor : concurrent.futures.Executor, optional
        Runs the tasks in parallel; the results come back in the order of ``tasks`` either
        way, so they are the same as without it when each task depends only on its
        arguments.

    >>> run_tasks([lambda: 1, lambda: 2], "tasks", mode="text")  # doctest: +ELLIPSIS
    2 tasks in ... s
    [1, 2]
    """
    tasks = list(tasks)
    with Progress(len(tasks), desc, mode=mode, file=file) as bar:
        if executor is None:
            out = []
            for task in tasks:
                out.append(task())
                bar.update()
            return out
        futures = [executor.submit(task) for task in tasks]
        for f in as_completed(futures):
            f.result()  # the first failure is raised here
            bar.update()
        return [f.result() for f in futures]
