"""Marker colours of feature tracks and objects (thesis 5.5.4, eq. 5.1/5.2).

Every feature type and object type has a base ``color`` (RGB 0..1) in the
config. A marker's colour is the base colour darkened by its probability;
``start`` = 0.25 keeps low-probability markers of different types apart:
"All markers with low probabilities would look black without it" (5.5.4).
The HTML report and the MCAP / Foxglove scene use this one function.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["MARKER_START", "marker_color"]

#: "The variable start is set to 0.25" (5.5.4).
MARKER_START = 0.25


def marker_color(base: Sequence[float], probability: float) -> tuple[float, float, float]:
    """Eq. 5.1/5.2: color_marker = color_base * (start + (1 - start) * probability).

    Args:
        base: The type's base colour, RGB in 0..1.
        probability: The track's or object's probability (clamped to 0..1).

    Returns:
        The marker colour, RGB in 0..1.
    """
    p = float(probability)
    p = 0.0 if p < 0.0 else 1.0 if p > 1.0 else p
    factor = MARKER_START + (1.0 - MARKER_START) * p  # eq. 5.1
    r, g, b = base
    return (_unit(r * factor), _unit(g * factor), _unit(b * factor))  # eq. 5.2


def _unit(c: float) -> float:
    return 0.0 if c < 0.0 else 1.0 if c > 1.0 else c
