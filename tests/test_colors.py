"""Eq. 5.1/5.2 (thesis 5.5.4): marker colour = base colour x (0.25 + 0.75 probability)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.colors import MARKER_START, marker_color
from victimfusion.report import marker_color as report_marker_color


def test_the_worked_numbers():
    assert MARKER_START == 0.25
    assert marker_color((1.0, 0.5, 0.0), 0.0) == (0.25, 0.125, 0.0)  # never black
    assert marker_color((1.0, 0.5, 0.0), 1.0) == (1.0, 0.5, 0.0)  # the base colour
    assert marker_color((0.8, 0.4, 1.0), 0.5) == pytest.approx((0.5, 0.25, 0.625))
    assert marker_color((1.0, 1.0, 1.0), 7.0) == (1.0, 1.0, 1.0)  # probability clamped
    assert marker_color((1.0, 1.0, 1.0), -1.0) == (0.25, 0.25, 0.25)


def test_the_report_uses_the_same_function():
    assert report_marker_color is marker_color


unit = st.floats(0.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(st.tuples(unit, unit, unit), unit, unit)
def test_brighter_with_probability_and_never_below_a_quarter(base, p, q):
    lo, hi = sorted((p, q))
    for a, b, c in zip(marker_color(base, lo), marker_color(base, hi), base, strict=True):
        assert 0.25 * c - 1e-12 <= a <= b + 1e-12 <= c + 2e-12
