"""What a replay found, for the rescue team: the summary lines and ``report.html``.

A replay has no ground truth, so its report is the map (turned by its yaw), the
robot's path (the sensors' positions in ``features.jsonl``), the tracks and
objects, the victims and QR texts found, and the evidence strips (the best view
of each object, ``evidence/``), all in one self-contained page.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..geometry.grid import OccupancyGrid
from . import _CSS, _html_table, render_coverage_svg, render_map_svg

__all__ = [
    "Findings",
    "findings",
    "findings_lines",
    "render_recording_report",
    "sensor_paths",
    "write_recording_report",
]

#: Object types a rescue team counts as victims (the operator's verified ones included).
VICTIM_CLASS_TYPES = ("victim", "verified_victim")
#: Places the world model is unsure of: for the operator to look at.
POSSIBLE_TYPES = ("possible_victim",)


@dataclass(frozen=True)
class Findings:
    """Victims, possible victims and QR texts of one run's objects."""

    victims: tuple[Mapping[str, Any], ...]
    possible: tuple[Mapping[str, Any], ...]
    qr: tuple[tuple[str, Mapping[str, Any]], ...]  # (text, the object that holds it)


def findings(objects: Sequence[Mapping[str, Any]], tracks: Sequence[Mapping[str, Any]]
             ) -> Findings:
    """The victims, possible victims and QR texts among ``objects`` (dicts of objects.json).

    A QR text is the ``text`` of a track an object holds (tracks.json).
    """
    texts = {t["id"]: t.get("text") for t in tracks if t.get("text")}
    qr = tuple((texts[tid], o) for o in objects for tid in o.get("tracks", ()) if tid in texts)
    return Findings(
        victims=tuple(o for o in objects if o["type"] in VICTIM_CLASS_TYPES),
        possible=tuple(o for o in objects if o["type"] in POSSIBLE_TYPES),
        qr=qr,
    )


def _at(o: Mapping[str, Any]) -> str:
    x, y, z = o["position"]
    return f"({x:.2f}, {y:.2f}, {z:.2f})"


def findings_lines(found: Findings) -> list[str]:
    """The summary a rescue team reads first: victims, possible victims, QR texts."""
    lines = [f"{len(found.victims)} victims, {len(found.possible)} possible victims, "
             f"{len(found.qr)} QR codes"]
    for o in found.victims:
        lines.append(f"  victim {o['id']} ({o['type']}) at {_at(o)}, P = {o['probability']:.2f}")
    for o in found.possible:
        lines.append(f"  possible victim {o['id']} at {_at(o)}, P = {o['probability']:.2f} "
                     "(for the operator to look at)")
    for text, o in found.qr:
        lines.append(f"  QR {text!r} at {_at(o)} ({o['id']})")
    return lines


def sensor_paths(features_jsonl: Path) -> dict[str, list[tuple[float, float]]]:
    """Each sensor frame's path in the map (x, y) from a run's features.jsonl (skipping
    lines that are not feature batches, and repeats of the same place)."""
    from ..runtime.jsonl import read_messages

    paths: dict[str, list[tuple[float, float]]] = {}
    if not features_jsonl.is_file():
        return paths
    for message in read_messages(features_jsonl):
        sensor = message.get("sensor")
        if not isinstance(sensor, dict):  # a verification
            continue
        x, y = (float(c) for c in sensor["position"][:2])
        path = paths.setdefault(str(sensor["frame"]), [])
        if not path or math.dist(path[-1], (x, y)) > 0.02:
            path.append((x, y))
    return paths


def _blank_grid(points: Sequence[Sequence[float]]) -> OccupancyGrid:
    """An all-unknown grid around ``points`` (a replay without a map still gets a figure)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2) if len(points) else np.zeros((1, 2))
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    res = 0.05
    shape = (int(math.ceil((hi[1] - lo[1]) / res)), int(math.ceil((hi[0] - lo[0]) / res)))
    return OccupancyGrid(np.full(shape, -1, dtype=np.int8), res, (float(lo[0]), float(lo[1]), 0.0))


def _evidence_html(evidence_dir: Path) -> str:
    index = evidence_dir / "index.json"
    if not index.is_file():
        return ""
    try:
        entries = json.loads(index.read_text())["objects"]
    except (OSError, ValueError, KeyError, TypeError):
        return '<p class="note">evidence/index.json could not be read.</p>'
    cells = []
    for e in entries:
        image = evidence_dir / str(e.get("file", ""))
        if not image.is_file():
            continue
        data = base64.b64encode(image.read_bytes()).decode("ascii")
        cells.append(
            f'<figure class="evidence"><img alt="{html.escape(str(e["id"]))}" '
            f'src="data:image/jpeg;base64,{data}"><figcaption>{html.escape(str(e["id"]))} '
            f'{html.escape(str(e.get("type", "")))}</figcaption></figure>'
        )
    return ("<h2>Evidence</h2><div class=\"strips\">" + "".join(cells) + "</div>") if cells else ""


def render_recording_report(
    grid: OccupancyGrid | None,
    tracks_document: Mapping[str, Any],
    objects_document: Mapping[str, Any],
    config: Config,
    title: str,
    paths: Mapping[str, Sequence[Sequence[float]]] | None = None,
    coverage: Mapping[str, Any] | None = None,
    evidence_dir: Path | None = None,
) -> str:
    """``report.html`` of a replay: map, path, tracks and objects, what was found, evidence."""
    tracks = list(tracks_document.get("tracks", []))
    objects = list(objects_document.get("objects", []))
    paths = {k: list(v) for k, v in (paths or {}).items() if len(v)}
    if grid is None:
        pts = [p for path in paths.values() for p in path]
        pts += [o["position"][:2] for o in objects] + [t["position"][:2] for t in tracks]
        grid = _blank_grid(pts)
    robots = [{"name": name, "path": [path[0]], "trajectory": path, "radius": 0.1}
              for name, path in paths.items()]
    svg = render_map_svg(grid, {"robots": robots}, tracks, objects, config)
    found = findings(objects, tracks)
    cards = [("victims", str(len(found.victims))), ("possible victims", str(len(found.possible))),
             ("QR codes", str(len(found.qr))), ("objects", str(len(objects))),
             ("feature tracks", str(len(tracks)))]
    card_html = "".join(
        f'<div class="card"><b>{html.escape(v)}</b>{html.escape(k)}</div>' for k, v in cards
    )
    css = _CSS + (".strips { display: flex; flex-wrap: wrap; gap: 0.8em; }\n"
                  ".evidence img { max-width: 360px; display: block; }\n")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{css}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="summary">{len(tracks)} feature tracks and {len(objects)} objects at the '
        "end of the recording.</p>",
        f'<div class="cards">{card_html}</div>',
        '<h2>Map</h2><figure id="map">', svg,
        '<figcaption class="note">Circles: feature tracks (left) and objects (right), radius to '
        "scale, colour of the type darkened by eq. 5.1/5.2. Blue: the sensors' path.</figcaption>"
        "</figure>",
    ]
    cov_svg = render_coverage_svg(grid, coverage) if coverage else ""
    if cov_svg:
        parts += ['<h2>Coverage</h2><figure id="coverage">', cov_svg, "</figure>"]
    rows = [("victim", o["id"], _at(o), f"{o['probability']:.3f}") for o in found.victims]
    rows += [("possible victim", o["id"], _at(o), f"{o['probability']:.3f}")
             for o in found.possible]
    rows += [(f"QR {text!r}", o["id"], _at(o), f"{o['probability']:.3f}") for text, o in found.qr]
    parts.append(_html_table("Found", ("what", "object", "position", "probability"), rows))
    parts.append(_html_table(
        "Objects", ("id", "type", "x", "y", "z", "radius", "probability", "tracks"),
        [(o["id"], o["type"], *(f"{c:.3f}" for c in o["position"]), f"{o['radius']:.3f}",
          f"{o['probability']:.3f}", ", ".join(o["tracks"])) for o in objects],
    ))
    if evidence_dir is not None:
        parts.append(_evidence_html(evidence_dir))
    parts.append("</body></html>")
    return "\n".join(parts)


def write_recording_report(run_dir: Path, config: Config, grid: OccupancyGrid | None,
                           title: str) -> Path:
    """Write ``run_dir/report.html`` from the run folder's files (tracks.json, objects.json,
    features.jsonl, coverage.json, evidence/); its path.

    Raises:
        OSError: a file cannot be read or the report cannot be written.
        ValueError: tracks.json or objects.json is not JSON.
    """
    from ..runtime.files import atomic_write_text

    tracks = json.loads((run_dir / "tracks.json").read_text())
    objects = json.loads((run_dir / "objects.json").read_text())
    coverage_file = run_dir / "coverage.json"
    coverage = json.loads(coverage_file.read_text()) if coverage_file.is_file() else None
    page = render_recording_report(
        grid, tracks, objects, config, title, paths=sensor_paths(run_dir / "features.jsonl"),
        coverage=coverage, evidence_dir=run_dir / "evidence",
    )
    target = run_dir / "report.html"
    atomic_write_text(target, page)
    return target
