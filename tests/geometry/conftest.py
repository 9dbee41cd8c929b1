"""Shared maps for the geometry tests."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.geometry.grid import OccupancyGrid


def make_room() -> OccupancyGrid:
    """A 10 m × 6 m room at 0.1 m: free inside, a wall at x ∈ [3.0, 3.2), unknown x ≥ 8.

    Origin (-1, -3): cell (col, row) covers x ∈ [-1 + 0.1·col, …), y ∈ [-3 + 0.1·row, …).
    The wall spans y ∈ [-1, 1) only, so rays at |y| > 1 pass it.
    """
    data = np.zeros((60, 100), dtype=np.int8)
    data[20:40, 40:42] = 100  # x in [3.0, 3.2), y in [-1, 1)
    data[:, 90:] = -1  # x >= 8: unexplored
    return OccupancyGrid(data, 0.1, (-1.0, -3.0, 0.0))


@pytest.fixture
def room() -> OccupancyGrid:
    """The room of :func:`make_room`."""
    return make_room()
