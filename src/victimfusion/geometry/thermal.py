"""Thermal image values and temperatures (thesis 4.1.2, eq. 4.4 and 4.5).

The thermoIMAGER TIM 160 publishes a 16-bit image whose value is
``temperature · 10 + 1000`` (eq. 4.4), so the representable range is
−100 °C (value 0) to 6453.5 °C (value 65535) in steps of 0.1 °C.
"""

from __future__ import annotations

import numpy as np

from ..errors import GeometryError

__all__ = ["RAW_MAX_CELSIUS", "RAW_MIN_CELSIUS", "celsius_to_raw", "raw_to_celsius"]

#: The temperatures that raw value 0 and 65535 stand for (eq. 4.5).
RAW_MIN_CELSIUS = (0 - 1000.0) / 10.0
RAW_MAX_CELSIUS = (65535 - 1000.0) / 10.0


def celsius_to_raw(celsius: object) -> np.ndarray:
    """Raw thermal values from temperatures in °C (eq. 4.4), rounded, as uint16.

    Raises:
        GeometryError: For NaN or temperatures outside −100 °C … 6453.5 °C.
    """
    t = np.asarray(celsius, dtype=float)
    if not np.isfinite(t).all():
        raise GeometryError("temperatures must be finite (no NaN or inf)")
    value = np.rint(t * 10.0 + 1000.0)  # eq. 4.4
    if (value < 0).any() or (value > 65535).any():
        raise GeometryError(
            f"temperatures must lie in {RAW_MIN_CELSIUS} .. {RAW_MAX_CELSIUS} °C to fit a 16-bit "
            f"thermal image; got {float(t.min())} .. {float(t.max())}"
        )
    return value.astype(np.uint16)


def raw_to_celsius(raw: object) -> np.ndarray:
    """Temperatures in °C (float64) from raw uint16 thermal values (eq. 4.5).

    Raises:
        GeometryError: For non-integer input or values outside 0 … 65535.
    """
    arr = np.asarray(raw)
    if not np.issubdtype(arr.dtype, np.integer):
        raise GeometryError(f"raw thermal values must be integers (uint16), got dtype {arr.dtype}")
    if arr.size and (arr.min() < 0 or arr.max() > 65535):
        raise GeometryError("raw thermal values must lie in 0 .. 65535 (uint16)")
    return (arr.astype(np.float64) - 1000.0) / 10.0  # eq. 4.5
