"""Images of the map: the page's background and the exported map with the victims marked."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..geometry.grid import OccupancyGrid
from ..report import _map_image

__all__ = ["map_image_size", "map_png", "victims_map_png"]


def map_png(grid: OccupancyGrid) -> bytes:
    """The occupancy grid as a grey PNG (black occupied, light grey unknown), north up.

    Large maps are reduced by block maximum as in the report, so thin walls survive.
    """
    import cv2

    image, _ = _map_image(grid)
    grey = np.flipud(np.round(image * 255.0).astype(np.uint8))  # row 0 is the lowest y
    ok, png = cv2.imencode(".png", grey)
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise RuntimeError("PNG encoding failed")
    return png.tobytes()


def map_image_size(grid: OccupancyGrid) -> tuple[float, float]:
    """Width and height in metres that :func:`map_png`'s image covers (its cells, padded to
    whole blocks when the map is reduced), along the map's own axes."""
    image, (x0, x1, y0, y1) = _map_image(grid)
    return x1 - x0, y1 - y0


def victims_map_png(
    grid: OccupancyGrid | None,
    victims: Sequence[Mapping[str, Any]],
    paths: Mapping[str, Sequence[Sequence[float]]] | None = None,
    title: str = "Victims",
) -> bytes:
    """A PNG of the map with the robot's path and every victim marked with its id (matplotlib)."""
    import io

    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 7), dpi=110)
    if grid is not None:
        from matplotlib.transforms import Affine2D

        image, extent = _map_image(grid)
        x0, y0, yaw = grid.origin  # the map turned by its yaw about its origin
        turn = Affine2D().rotate_around(x0, y0, yaw) + ax.transData
        shown = ax.imshow(image, cmap="gray", vmin=0, vmax=1, origin="lower", extent=extent)
        shown.set_transform(turn)
        corners = np.array([[extent[0], extent[2]], [extent[1], extent[2]],
                            [extent[1], extent[3]], [extent[0], extent[3]]])
        turned = Affine2D().rotate_around(x0, y0, yaw).transform(corners)
        ax.update_datalim(turned)
        ax.autoscale_view()
    for path in (paths or {}).values():
        pts = np.asarray(path, dtype=float).reshape(-1, 2)
        if len(pts):
            ax.plot(pts[:, 0], pts[:, 1], "-", color="#1f5fbf", lw=1.2, alpha=0.8)
    for v in victims:
        x, y = v["position"][:2]
        verified = v["type"] != "victim"  # the export's other type: the operator's confirm
        ax.plot(
            [x],
            [y],
            marker="*",
            ms=16,
            color=v.get("color", "#ff0000"),
            mec="black",
            mew=1.0,
            ls="none",
        )
        what = "verified" if verified else f"P={float(v['probability']):.2f}"
        label = f"{v['id']} ({what})"
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(8, 6), fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
