"""Fixtures shared by all tests."""

from __future__ import annotations

import pytest

from victimfusion import load_config
from victimfusion.config import Config


@pytest.fixture
def default_config() -> Config:
    return load_config()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--fuzz-long",
        action="store_true",
        default=False,
        help="run the fuzz suite (tests/test_fuzz.py) with >= 10 000 cases each; "
        "the same as VICTIMFUSION_FUZZ_LONG=1",
    )


def pytest_configure(config: pytest.Config) -> None:
    import os

    if config.getoption("--fuzz-long"):
        os.environ["VICTIMFUSION_FUZZ_LONG"] = "1"
