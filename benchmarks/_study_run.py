"""What the committed notebook studies (``bench_ga_factors.py``, ``bench_beyond_box.py``)
share: their one option and the machine they record."""

from __future__ import annotations

import argparse
import os
import platform
import sys

import numpy as np


def workers_from(doc, argv=None):
    """``--workers N`` (default 2, at least 1) from ``argv``; ``doc`` gives the description."""
    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error(f"--workers must be >= 1 (got {args.workers})")
    return args.workers


def machine(load_before):
    """The machine and its load, as the JSON records them."""
    return {"load_average_before": load_before, "load_average_after": os.getloadavg(),
            "cpu_count": os.cpu_count(), "python": sys.version.split()[0],
            "numpy": np.__version__, "platform": platform.platform()}
