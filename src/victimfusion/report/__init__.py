"""The HTML report of a simulator run: one self-contained file (``report.html``).

The map with the robots' paths, the ground-truth objects, the feature tracks
and the detected objects drawn as circles of their radius in their type's
colour (config ``color``), darkened by the marker brightness of eq. 5.1/5.2
(``factor = 0.25 + 0.75 * probability``; "All markers with low probabilities
would look black without it", 5.5.4), a legend, and the evaluation tables of
chapter 6 as HTML tables. The figure is rendered by matplotlib (Agg backend)
to SVG in memory and inlined, so the file needs nothing from the network.
"""

from __future__ import annotations

import html
import io
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..colors import MARKER_START, marker_color
from ..config import Config
from ..evaluation.tables import tables
from ..geometry.grid import OccupancyGrid

__all__ = ["MARKER_START", "marker_color", "render_coverage_svg", "render_map_svg", "render_report"]

#: How the report's map names each object's verdict (evaluation.victims).
VERDICT_LABELS = {
    "correct": "correct",
    "wrong_type": "wrong type",
    "false": "false",
    "false_victim": "FALSE VICTIM",
    "duplicate_victim": "duplicate victim",
    "area_report": "area report",
}
VERDICT_COLORS = {
    "correct": "#006400",
    "wrong_type": "#b36b00",
    "false": "#8b0000",
    "false_victim": "#d00000",
    "duplicate_victim": "#d00000",
    "area_report": "#b36b00",
}

#: The map image is reduced to at most this many pixels a side, keeping every
#: occupied cell (block maximum): matplotlib would drop thin walls when it
#: scales a large grid down to the figure by itself.
MAP_IMAGE_PX = 480


def _map_image(grid: OccupancyGrid) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """Grey levels of the map (black occupied, light grey unknown, white free) and its extent."""
    data = grid.data.astype(np.int16)
    f = max(1, math.ceil(max(data.shape) / MAP_IMAGE_PX))
    if f > 1:
        h, w = data.shape
        padded = np.pad(data, ((0, -h % f), (0, -w % f)), constant_values=-1)
        # occupied wins, then free; a block is unknown only when all of it is
        data = padded.reshape(padded.shape[0] // f, f, padded.shape[1] // f, f).max(axis=(1, 3))
    x, y, _ = grid.origin
    size = grid.resolution * f
    extent = (x, x + data.shape[1] * size, y, y + data.shape[0] * size)
    img = np.where(data < 0, 0.8, 1.0 - 0.85 * np.clip(data, 0, 100) / 100.0)
    return img, extent


def _turned_extent(grid: OccupancyGrid) -> tuple[float, float, float, float]:
    """The map-frame bounding box of the map turned by its yaw (what :func:`_draw_map` draws)."""
    _, extent = _map_image(grid)
    x0, y0, yaw = grid.origin
    c, s = math.cos(yaw), math.sin(yaw)
    xs, ys = [], []
    for x, y in ((extent[0], extent[2]), (extent[1], extent[2]), (extent[1], extent[3]),
                 (extent[0], extent[3])):
        xs.append(x0 + c * (x - x0) - s * (y - y0))
        ys.append(y0 + s * (x - x0) + c * (y - y0))
    return min(xs), max(xs), min(ys), max(ys)


def _draw_map(ax: Any, grid: OccupancyGrid) -> None:
    """Draw the map on ``ax``, turned by its origin's yaw about its origin (REP-105 maps may be
    turned); :func:`_turned_extent` is the box it covers."""
    from matplotlib.transforms import Affine2D

    image, extent = _map_image(grid)
    x0, y0, yaw = grid.origin
    shown = ax.imshow(image, cmap="gray", vmin=0.0, vmax=1.0, origin="lower", extent=extent,
                      interpolation="nearest")
    shown.set_transform(Affine2D().rotate_around(x0, y0, yaw) + ax.transData)


#: Where a label may go beside its point (offset in points, horizontal alignment): the
#: preferred place first, then the others, so labels of near objects do not overlap.
LABEL_PLACES = ((4, 4, "left"), (4, -9, "left"), (-4, 4, "right"), (-4, -9, "right"),
                (4, 14, "left"), (4, -19, "left"), (-4, 14, "right"), (-4, -19, "right"))


def _place_labels(fig: Any, labels: Sequence[tuple[Any, str, tuple[float, float],
                                                   tuple[int, int], str, str]]) -> None:
    """Put each label at the first of its places that overlaps no label placed before and
    stays inside its axes (the preferred place when none does)."""
    renderer = fig.canvas.get_renderer()
    placed: list[Any] = []
    for ax, text, xy, preferred, color, weight in labels:
        inside = ax.get_window_extent(renderer)
        first = next((p for p in LABEL_PLACES if p[:2] == preferred), LABEL_PLACES[0])
        chosen = None
        for dx, dy, ha in (first, *(p for p in LABEL_PLACES if p is not first)):
            label = ax.annotate(text, xy, textcoords="offset points", xytext=(dx, dy),
                                fontsize=6.5, color=color, fontweight=weight, ha=ha)
            box = label.get_window_extent(renderer)
            fits = (box.x0 >= inside.x0 and box.x1 <= inside.x1 and box.y0 >= inside.y0
                    and box.y1 <= inside.y1)
            if fits and not any(box.overlaps(other) for other in placed):
                chosen = (label, box)
                break
            label.remove()
        if chosen is None:
            dx, dy, ha = first
            label = ax.annotate(text, xy, textcoords="offset points", xytext=(dx, dy),
                                fontsize=6.5, color=color, fontweight=weight, ha=ha)
            chosen = (label, label.get_window_extent(renderer))
        placed.append(chosen[1])


def render_map_svg(
    grid: OccupancyGrid,
    ground_truth: Mapping[str, Any],
    tracks: Sequence[Mapping[str, Any]],
    objects: Sequence[Mapping[str, Any]],
    config: Config,
    victims: Mapping[str, Any] | None = None,
) -> str:
    """The map with paths, ground truth, tracks (left) and objects (right) as inline SVG.

    With the evaluation's ``victims`` section, each object on the right is
    labelled with its id and verdict (correct, false victim, wrong type, ...)
    and each ground-truth object nothing matched is ringed as missed.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    plt.rcParams["svg.fonttype"] = "none"
    verdicts = {o["id"]: o["verdict"] for o in (victims or {}).get("per_object", [])}
    missed = list((victims or {}).get("missed_objects", []))
    extent = _turned_extent(grid)
    aspect = (extent[3] - extent[2]) / max(extent[1] - extent[0], 1e-9)
    width = 13.0
    fig, axes = plt.subplots(1, 2, figsize=(width, min(max(width / 2 * aspect, 3.5), 9.0) + 1.2))
    titles = ("Feature tracks", "Objects")
    labels: list[tuple[Any, str, tuple[float, float], tuple[int, int], str, str]] = []
    for ax, title, items, kind in (
        (axes[0], titles[0], tracks, "track"),
        (axes[1], titles[1], objects, "object"),
    ):
        _draw_map(ax, grid)
        for robot in ground_truth.get("robots", []):
            traj = np.asarray(robot.get("trajectory") or [], dtype=float)
            path = np.asarray(robot["path"], dtype=float)
            if len(traj):
                ax.plot(traj[:, 0], traj[:, 1], "-", color="#1f5fbf", lw=1.5, alpha=0.8)
            ax.add_patch(
                Circle(tuple(path[0]), robot.get("radius", 0.3), fc="#1f5fbf", ec="none", alpha=0.6)
            )
            ax.plot(path[:, 0], path[:, 1], "o", color="#1f5fbf", ms=3)
        for obj in ground_truth.get("objects", []):
            x, y = obj["position"][:2]
            ax.plot([x], [y], marker="x", color="black", ms=7, mew=1.6)
            labels.append((ax, obj["name"], (x, y), (4, 4), "#222222", "normal"))
        for f in ground_truth.get("false_features", []):
            x, y = f["position"][:2]
            ax.plot([x], [y], marker="+", color="#888888", ms=6, mew=1.2)
        for item in items:
            if kind == "track":
                cfg = config.feature_types.get(item["feature_type"])
            else:
                cfg = config.object_types.get(item["type"])
            base = cfg.color if cfg is not None else (0.5, 0.5, 0.5)
            color = marker_color(base, item["probability"])
            x, y = item["position"][:2]
            r = max(float(item["radius"]), 0.04)
            ax.add_patch(Circle((x, y), r, fc=(*color, 0.55), ec=color, lw=1.2))
            if kind == "object" and item["id"] in verdicts:
                v = verdicts[item["id"]]
                labels.append((ax, f"{item['id'].rpartition('/')[2]} {VERDICT_LABELS.get(v, v)}",
                               (x, y), (4, -9), VERDICT_COLORS.get(v, "#222222"), "bold"))
        if kind == "object":
            for m in missed:
                x, y = m["position"][:2]
                ax.add_patch(Circle((x, y), 0.2, fc="none", ec="#d00000", lw=1.4, ls="--"))
                labels.append((ax, f"missed {m['name']}", (x, y), (4, -9), "#d00000", "bold"))
        ax.set_title(title)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        used = sorted({i["feature_type"] if kind == "track" else i["type"] for i in items})
        handles = [Line2D([], [], color="#1f5fbf", lw=1.5, label="robot path")]
        if ground_truth.get("objects"):
            handles.append(
                Line2D([], [], color="black", marker="x", ls="none", label="ground truth object")
            )
        if ground_truth.get("false_features"):
            handles.append(
                Line2D(
                    [], [], color="#888888", marker="+", ls="none", label="persistent false feature"
                )
            )
        for name in used:
            cfg = (config.feature_types if kind == "track" else config.object_types).get(name)
            base = cfg.color if cfg is not None else (0.5, 0.5, 0.5)
            handles.append(Line2D([], [], color=base, marker="o", ls="none", ms=8, label=name))
        ax.legend(
            handles=handles,
            fontsize=7,
            loc="upper left",
            bbox_to_anchor=(0.0, -0.12),
            ncol=3,
            frameon=False,
        )
    fig.tight_layout()
    _place_labels(fig, labels)
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    plt.close(fig)
    svg = buf.getvalue()
    start = svg.find("<svg")
    return svg[start:] if start >= 0 else svg


_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1300px; color: #1b1b1b; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
.summary { color: #444; }
.cards { display: flex; gap: 1em; flex-wrap: wrap; margin: 1em 0; }
.card { background: #f3f6fb; border-radius: 6px; padding: 0.6em 1em; min-width: 9em; }
.card b { display: block; font-size: 1.5em; }
figure { margin: 0; } figure svg { width: 100%; height: auto; }
table { border-collapse: collapse; margin: 0.5em 0 1em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.7em; text-align: right; }
th { background: #eef1f5; } td:first-child, th:first-child { text-align: left; }
tr:nth-child(even) td { background: #fafafa; }
.note { color: #666; font-size: 0.85em; }
"""


def _html_table(title: str, header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
    )
    return (
        f"<h2>{html.escape(title)}</h2>\n<table><thead><tr>{head}</tr></thead>"
        f"<tbody>{body}</tbody></table>"
    )


def render_coverage_svg(grid: OccupancyGrid, coverage: Mapping[str, Any]) -> str:
    """One panel per feature type: the looks per cell of ``coverage.json`` over the map."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams["svg.fonttype"] = "none"
    extent = _turned_extent(grid)
    types = list(coverage.get("looks", {}))
    if not types:
        return ""
    rows, cols = coverage["shape"]
    x0, y0 = coverage["origin"]
    res = coverage["resolution"]
    cov_extent = (x0, x0 + cols * res, y0, y0 + rows * res)
    n = len(types)
    fig, axes = plt.subplots(1, n, figsize=(min(4.2 * n, 13.0), 3.4), squeeze=False)
    for ax, ftype in zip(axes[0], types, strict=True):
        looks = np.asarray(coverage["looks"][ftype], dtype=float)
        _draw_map(ax, grid)
        shown = np.ma.masked_where(looks <= 0, np.log10(np.maximum(looks, 1.0)) + 0.3)
        im = ax.imshow(shown, cmap="viridis", origin="lower", extent=cov_extent, alpha=0.75)
        ax.set_title(f"{ftype}: looks per cell", fontsize=9)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        bar = fig.colorbar(im, ax=ax, fraction=0.04)
        bar.set_label("log10 looks", fontsize=7)
        bar.ax.tick_params(labelsize=6)
    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    plt.close(fig)
    svg = buf.getvalue()
    start = svg.find("<svg")
    return svg[start:] if start >= 0 else svg


def render_report(
    grid: OccupancyGrid,
    ground_truth: Mapping[str, Any],
    tracks_document: Mapping[str, Any],
    objects_document: Mapping[str, Any],
    evaluation: Mapping[str, Any],
    config: Config,
    title: str | None = None,
    coverage: Mapping[str, Any] | None = None,
) -> str:
    """``report.html``: one self-contained page (inline SVG figures, HTML tables).

    With ``coverage`` (``coverage.json``), a second figure shows where each
    feature type's sensors looked, so "no victim here" can be told from
    "never looked here".
    """
    tracks = list(tracks_document.get("tracks", []))
    objects = list(objects_document.get("objects", []))
    victims = evaluation.get("victims")
    svg = render_map_svg(grid, ground_truth, tracks, objects, config, victims)
    rows = {r["type"]: r for r in evaluation["objects"]}
    correct = sum(r["correct"] for r in rows.values())
    duration = evaluation.get("duration") or 0.0
    mean_err = evaluation.get("mean_position_error")
    cards = []
    if victims:
        cards += [
            ("false victims", str(victims["false_victims"])),
            (
                "missed victims (detectable)",
                f"{victims['missed_victims']} ({victims['missed_detectable_victims']})",
            ),
            ("duplicate victims", str(victims["duplicate_victims"])),
            ("victims found", f"{victims['found_victims']} / {victims['true_victims']}"),
        ]
    cards += [
        ("objects found correctly", f"{correct} / {len(ground_truth['objects'])}"),
        ("false objects", str(sum(r["false"] for r in rows.values()))),
        ("wrong type", str(sum(r["wrong_type"] for r in rows.values()))),
        ("mean position error", "-" if mean_err is None else f"{mean_err:.3f} m"),
        ("simulated time", f"{duration:.1f} s"),
    ]
    card_html = "".join(
        f'<div class="card"><b>{html.escape(v)}</b>{html.escape(k)}</div>' for k, v in cards
    )
    name = title or f"victimfusion run: {ground_truth.get('scenario')}"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(name)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(name)}</h1>",
        f'<p class="summary">Scenario <b>{html.escape(str(ground_truth.get("scenario")))}</b>, '
        f"seed {html.escape(str(ground_truth.get('seed')))}, "
        f"{len(tracks)} feature tracks and {len(objects)} objects at the end of the run.</p>",
        f'<div class="cards">{card_html}</div>',
        '<h2>Map</h2><figure id="map">',
        svg,
        '<figcaption class="note">Circles: feature tracks (left) and objects (right), radius '
        "to scale, colour of the type darkened by eq. 5.1/5.2 (factor = 0.25 + 0.75 · "
        "probability), labelled with their id and verdict; dashed red ring: a ground-truth "
        "object nothing matched. ×: ground truth. Blue: robot path and start."
        "</figcaption></figure>",
    ]
    cov_svg = render_coverage_svg(grid, coverage) if coverage else ""
    if cov_svg:
        parts += [
            '<h2>Coverage</h2><figure id="coverage">',
            cov_svg,
            '<figcaption class="note">Where each feature type\'s sensors could see the cell '
            f"centre at {coverage['height']} m (field of view and walls, as the trackers' "
            "unseen test), counted at most every "
            f"{coverage['min_interval']} s per sensor; blank: never looked at.</figcaption>"
            "</figure>",
        ]
    for table in tables(evaluation):
        parts.append(_html_table(table.title, table.header, table.rows))
    found = [o for o in objects]
    parts.append(
        _html_table(
            "Detected Objects",
            ("id", "type", "x", "y", "z", "radius", "probability", "tracks"),
            [
                (
                    o["id"],
                    o["type"],
                    *(f"{c:.3f}" for c in o["position"]),
                    f"{o['radius']:.3f}",
                    f"{o['probability']:.3f}",
                    ", ".join(o["tracks"]),
                )
                for o in found
            ],
        )
    )
    if math.isfinite(float(evaluation.get("match_distance", 0.5))):
        parts.append(
            f'<p class="note">Matching within {evaluation["match_distance"]} m '
            f"(one-to-one, linear assignment); feature outliers beyond "
            f"{evaluation['outlier_distance']} m. Tables as in thesis chapter 6.</p>"
        )
    parts.append("</body></html>")
    return "\n".join(parts)
