"""Fixtures shared by all tests."""

from __future__ import annotations

import pytest

from victimfusion import load_config
from victimfusion.config import Config


@pytest.fixture
def default_config() -> Config:
    return load_config()
