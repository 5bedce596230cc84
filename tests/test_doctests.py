"""The examples in the docstrings of ``src/robotadapt`` run as tests, one test per module.

Every module whose source holds a ``>>>`` example is collected (a new module needs no entry
here); the modules whose examples take more than about 5 s (they compile simulations or
symbolic derivations) are in the slow group, ``make test-all``.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

import robotadapt

SOURCE = Path(robotadapt.__file__).parent

SLOW = frozenset({
    "robotadapt.dynamics.symbolic",      # 5.6 s: sympy derivations and simplification
    "robotadapt.identify._excitation",   # 6.5 s: optimised excitation trajectories
    "robotadapt.native._api",            # 12.6 s cold: traces and compiles closed loops in C
    "robotadapt.study.metrics",          # 10.3 s cold: compiles the metrics program
    "robotadapt.sweep.spec",             # 12.7 s cold: simulates the regressor columns of groups
    "robotadapt.sim.batch",              # 10.6 s: compiles batched simulations
    "robotadapt.sim.simulate",           # 9.0 s: compiles simulations
})
"""Modules whose examples take more than about 5 s (run time after the imports, measured on 2 CPU cores)."""


def _modules_with_examples() -> list[str]:
    names = []
    for path in sorted(SOURCE.rglob("*.py")):
        if ">>>" not in path.read_text(encoding="utf-8"):
            continue
        parts = path.relative_to(SOURCE.parent).with_suffix("").parts
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


MODULES = _modules_with_examples()


def test_the_slow_group_names_modules_with_examples():
    assert SLOW <= set(MODULES), sorted(SLOW - set(MODULES))


@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.slow) if name in SLOW else name
                                  for name in MODULES])
def test_docstring_examples(name):
    module = importlib.import_module(name)
    failures, tests = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert tests > 0, f"{name}: '>>>' in the source but no docstring example found"
    assert failures == 0, f"{name}: {failures} of {tests} examples failed (the output above shows which)"
