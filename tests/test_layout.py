"""The package's layout keeps its promises: the core imports neither ``studies`` nor ``viz``
(the command line's ``figures`` command is the one door to the drawing code), and no module
imports another module's private (``_name``) functions."""

from __future__ import annotations

import ast
from pathlib import Path

import ellipse_planner

PACKAGE = Path(ellipse_planner.__file__).resolve().parent


def _imports(path):
    """``(module, names)`` of every ``from ... import ...`` in a file, resolved to dotted
    names inside the package."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(parts[:-node.level])
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            yield module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []


def test_core_imports_neither_studies_nor_viz():
    for path in sorted(PACKAGE.glob("*.py")):
        for module, _ in _imports(path):
            if module.startswith(("ellipse_planner.studies", "ellipse_planner.viz")):
                assert path.name == "cli.py", f"{path.name} imports {module}"


def test_no_module_imports_a_private_name_from_another():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for module, names in _imports(path):
            if not module.startswith("ellipse_planner"):
                continue
            offenders += [f"{path.relative_to(PACKAGE)}: {module}.{n}" for n in names
                          if n.startswith("_") and not n.startswith("__")]
    assert offenders == []


def test_studies_and_viz_are_subpackages_and_the_core_is_flat():
    core = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__", "__main__"}
    assert {"geometry", "scenario", "paths", "safe_sets", "objective", "certify", "ga",
            "minimizers", "planner", "robustness", "cli", "checks"} <= core
    assert (PACKAGE / "studies" / "__init__.py").exists()
    assert (PACKAGE / "viz" / "__init__.py").exists()
    assert not core & {"figures", "widgets", "tuning", "validation", "study", "beyond_box"}


def test_no_import_cycle_among_the_packages_modules():
    """Issue 20: scenario, geometry and checks imported each other (checks reached back into
    scenario).  The module graph (``from . import x`` counts as importing module ``x``) has
    no cycle."""
    graph = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        deps = set()
        for module, names in _imports(path):
            if not module.startswith("ellipse_planner"):
                continue
            subs = [f"{module}.{n}" for n in names
                    if (PACKAGE.parent / Path(*f"{module}.{n}".split("."))).with_suffix(
                        ".py").exists()]
            deps.update(subs or [module])
        graph[name] = deps - {name}
    state = {}

    def visit(node, trail):
        state[node] = "open"
        for dep in sorted(graph.get(node, ())):
            if dep == "ellipse_planner":  # the package's __init__ gathers, nothing imports it
                continue
            assert state.get(dep) != "open", " -> ".join(trail + [dep])
            if dep not in state:
                visit(dep, trail + [dep])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert graph["ellipse_planner.checks"] <= set()  # a leaf


def test_slow_tests_are_marked_and_make_test_still_runs_them():
    root = PACKAGE.parents[1]
    text = (root / "pyproject.toml").read_text(encoding="utf-8")
    assert '"slow: ' in text
    make = (root / "Makefile").read_text(encoding="utf-8")
    target = make.split("\ntest: ", 1)[1].split("\n\n", 1)[0]
    assert "-m slow" not in target and "not slow" not in target
    marked = [p.name for p in (root / "tests").glob("test_*.py")
              if "@pytest.mark.slow" in p.read_text(encoding="utf-8")]
    assert {"test_cli.py", "test_sweep.py"} <= set(marked)
