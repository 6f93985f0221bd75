import os
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
import pytest
from hypothesis import settings

# CI runs the same examples every time, so a red build is reproducible; locally hypothesis
# explores new examples on each run.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


class FrozenResult(Mapping):
    """A read-only view of a plan's result: attributes and keys as on the ``OptimizeResult``,
    arrays that cannot be written, no attribute that can be set."""

    def __init__(self, result):
        fields = {}
        for key, value in result.items():
            if isinstance(value, np.ndarray):
                value = value.copy()
                value.flags.writeable = False
            fields[key] = value
        object.__setattr__(self, "_fields", MappingProxyType(fields))

    def __getattr__(self, name):
        try:
            return self._fields[name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name, value):
        raise AttributeError(f"a shared plan result is read-only (tried to set {name!r})")

    def __getitem__(self, key):
        return self._fields[key]

    def __iter__(self):
        return iter(self._fields)

    def __len__(self):
        return len(self._fields)


@pytest.fixture(scope="session")
def paper_plan():
    """``plan(paper_scenario(), rng=0)``, the path many tests start from, computed once."""
    from ellipse_planner import paper_scenario, plan

    return FrozenResult(plan(paper_scenario(), rng=0))
