"""The command line starts without the numeric stack: ``--help``, ``--version`` and ``list``
import no JAX (nor numpy, sympy, matplotlib); ``import robotadapt`` is lazy, every public
name still resolves, and JAX's 64-bit mode is on as soon as a module that uses JAX is in.

Each check runs in a fresh interpreter (``sys.modules`` of this process already holds JAX)
and looks at ``sys.modules``, never at the wall clock.
"""

from __future__ import annotations

import importlib.metadata
import json
import subprocess
import sys

import pytest

import robotadapt
from robotadapt import config
from robotadapt.config import _catalog

HEAVY = ("jax", "jaxlib", "equinox", "numpy", "scipy", "sympy", "matplotlib", "pandas")
"""Modules the light commands must not import."""

_PROBE = """
import contextlib, io, json, sys
from robotadapt import cli
out = io.StringIO()
with contextlib.redirect_stdout(out):
    status = cli.main(json.loads(sys.argv[1]))
print(json.dumps({"status": status, "out": out.getvalue(),
                  "heavy": sorted(name for name in json.loads(sys.argv[2]) if name in sys.modules)}))
"""


def _probe(argv: list[str]) -> dict:
    done = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(argv), json.dumps(HEAVY)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["list"], ["list", "--names"]],
                         ids=lambda argv: " ".join(argv))
def test_light_commands_import_no_numeric_stack(argv):
    result = _probe(argv)
    assert result["status"] == 0
    assert result["heavy"] == [], f"robotadapt {' '.join(argv)} imported {result['heavy']}"


def test_version_from_the_installed_metadata():
    expected = f"robotadapt {importlib.metadata.version('robotadapt')}"
    assert _probe(["--version"])["out"].strip() == expected == f"robotadapt {robotadapt.__version__}"
    done = subprocess.run([sys.executable, "-m", "robotadapt", "--version"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == expected


def test_list_shows_every_builtin_and_its_description():
    result = _probe(["list"])
    lines = result["out"].splitlines()
    assert [line.split()[0] for line in lines] == list(config.builtin_names())
    for line, entry in zip(lines, _catalog.builtin_catalog()):
        words = " ".join(entry.description.split()).split()
        assert " ".join(line.split()[1:]).removeprefix(f"suite of {len(entry.members)}: ").startswith(
            " ".join(words[:5]))


def test_catalogue_agrees_with_the_validating_loader():
    """The light reader (tomllib, no schema) against :func:`robotadapt.config.load` (inheritance, validation)."""
    assert _catalog.builtin_names() == config.builtin_names()
    for entry in _catalog.builtin_catalog():
        loaded = config.load(entry.name)
        assert entry.description == loaded.description and entry.description, entry.name
        assert entry.kind == ("suite" if isinstance(loaded, config.Suite) else "scenario")
        if entry.kind == "suite":
            assert entry.members == tuple(scenario.name for scenario in loaded.scenarios)
        else:
            assert entry.members == ()


def test_catalogue_unknown_name_lists_the_builtins():
    with pytest.raises(robotadapt.ConfigError, match="unknown built-in scenario 'nope'.*thesis-case3"):
        _catalog.builtin_entry("nope")


_LAZY_PACKAGE = """
import json, sys
import robotadapt as ra
before = "jax" in sys.modules
missing = [name for name in ra.__all__ if name not in dir(ra)]
resolved = {name: type(getattr(ra, name)).__name__ for name in ra.__all__}
import jax.numpy as jnp
print(json.dumps({"before": before, "missing": missing, "resolved": len(resolved),
                  "dtype": str(jnp.ones(2).dtype), "same": ra.simulate is ra.sim.simulate,
                  "renamed": ra.derive_equations.__name__}))
"""


def test_package_is_lazy_and_every_public_name_resolves():
    done = subprocess.run([sys.executable, "-c", _LAZY_PACKAGE], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["before"] is False, "import robotadapt imported JAX"
    assert result["missing"] == [] and result["resolved"] == len(robotadapt.__all__)
    assert result["dtype"] == "float64", "JAX's 64-bit mode is off after using robotadapt"
    assert result["same"] and result["renamed"] == "derive"


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        robotadapt.no_such_name  # noqa: B018


_X64_FIRST = """
import importlib, sys
import jax.numpy as jnp
importlib.import_module(sys.argv[1])
print(jnp.ones(2).dtype)
"""


@pytest.mark.parametrize("module", ["robotadapt.model.chain", "robotadapt.dynamics.rnea", "robotadapt.sam",
                                    "robotadapt.reference._trajectory", "robotadapt.control.pd"])
def test_any_module_that_uses_jax_turns_64_bit_mode_on(module):
    done = subprocess.run([sys.executable, "-c", _X64_FIRST, module], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "float64"


def test_help_that_lists_builtin_robots_is_built_when_printed(capsys):
    """``identify``'s description is a function (it imports the robots): ``--help`` still lists them."""
    from robotadapt import cli, robots

    assert cli.main(["identify", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert all(name in out for name in robots.list_robots()) and "sam-simple-chain" in out
