"""Fixtures of the simulator tests: runs of the built-in scenarios, computed once."""

from __future__ import annotations

import pytest

from victimfusion.sim import load_scenario
from victimfusion.sim.runs import run_scenario


@pytest.fixture(scope="session")
def ideal_run():
    return run_scenario(load_scenario("ideal"), seed=7)


@pytest.fixture(scope="session")
def moving_run():
    return run_scenario(load_scenario("moving-robot"), seed=11)
