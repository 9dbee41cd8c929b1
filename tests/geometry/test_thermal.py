"""Thermal values (eq. 4.4, 4.5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from victimfusion.errors import GeometryError
from victimfusion.geometry.thermal import celsius_to_raw, raw_to_celsius


def test_known_values():
    raw = celsius_to_raw([0.0, 36.6, 100.0, -100.0])
    assert raw.dtype == np.uint16 and raw.tolist() == [1000, 1366, 2000, 0]
    np.testing.assert_allclose(raw_to_celsius(np.array([1000, 1366, 65535], np.uint16)),
                               [0.0, 36.6, 6453.5])


@given(st.integers(0, 65535))
def test_raw_round_trip(value):
    assert celsius_to_raw(raw_to_celsius(np.uint16(value))) == value


def test_out_of_range_and_bad_dtype():
    with pytest.raises(GeometryError, match="-100.0 .. 6453.5"):
        celsius_to_raw(-150.0)
    with pytest.raises(GeometryError, match="finite"):
        celsius_to_raw([np.nan])
    with pytest.raises(GeometryError, match="float64"):
        raw_to_celsius(np.array([1000.5]))
