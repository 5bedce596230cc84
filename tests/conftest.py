"""Shared fixtures: the standard robots of the thesis and a seeded random-chain factory.

``oracles.Robot`` objects are the oracles' independent description (typed from the thesis
tables); the ``*_chain`` fixtures are the library's models of the same robots.
"""

from __future__ import annotations

import numpy as np
import pytest

import oracles
import robotadapt as ra


@pytest.fixture(scope="session")
def true_params():
    """Table 4.1 "True" row (as in ``robotadapt.sam``)."""
    return dict(ra.sam.TABLE_4_1_TRUE)


@pytest.fixture(scope="session")
def full_params(true_params):
    """Table 4.1 "True" plus nonzero Ixx1, Ixx2 and a payload inertia."""
    return {**true_params, **oracles.EXTRA_INERTIA}


@pytest.fixture(scope="session")
def simple_chain(true_params):
    return ra.sam.simple_chain(true_params)


@pytest.fixture(scope="session")
def complex_chain(true_params):
    return ra.sam.complex_chain(true_params)


@pytest.fixture(scope="session")
def complex_chain_full(full_params):
    return ra.sam.complex_chain(full_params)


@pytest.fixture(scope="session")
def random_robot():
    """Factory ``random_robot(seed, n_links=None) -> (oracles.Robot, robotadapt.Chain)``."""

    def make(seed, n_links=None):
        robot = oracles.random_robot(seed, n_links)
        return robot, robot.to_chain()

    return make


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def pytest_sessionfinish(session):
    """Under pytest-xdist, a worker hands its disagreements to the controller, which prints the table."""
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:
        workeroutput["oracle_disagreements"] = {name: list(pair) for name, pair in oracles.DISAGREEMENTS.items()}


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """xdist's controller: fold a finished worker's disagreements into this process's table."""
    for name, (error_abs, error_rel) in getattr(node, "workeroutput", {}).get("oracle_disagreements", {}).items():
        old_abs, old_rel = oracles.DISAGREEMENTS.get(name, (0.0, 0.0))
        oracles.DISAGREEMENTS[name] = (max(old_abs, error_abs), max(old_rel, error_rel))


def pytest_terminal_summary(terminalreporter):
    """Print the largest disagreement measured against every oracle in this session."""
    if not oracles.DISAGREEMENTS:
        return
    terminalreporter.section("largest disagreement per oracle (abs, abs / max|oracle|)")
    width = max(len(name) for name in oracles.DISAGREEMENTS)
    for name, (error, relative) in sorted(oracles.DISAGREEMENTS.items()):
        terminalreporter.write_line(f"{name:<{width}}  {error:10.3e}  {relative:10.3e}")
