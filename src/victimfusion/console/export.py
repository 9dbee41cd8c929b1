"""The victims list as the team hands it over: CSV, GeoJSON-like JSON and a map PNG.

``victims.csv`` and ``victims.json`` list every object of a victim type
(``victim``: found by the detectors, not yet confirmed; ``verified_victim``:
confirmed by the operator or placed by them with "victim here") with its id,
type, position in ``map``, probability, who verified it and when, and when it
was first and last seen. ``victims.png`` is the map with the robot's path and
the victims marked. Rejected objects (``false_victim``) are not victims.

:func:`export_run` rebuilds the state from a run folder's journal (the same
replay as ``--resume``), so it works on a finished, stopped or killed run.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..config import Config, load_config
from ..geometry.grid import OccupancyGrid
from ..runtime.files import atomic_write_bytes, atomic_write_text
from ..runtime.journal import (
    JOURNAL_FILE,
    JournalError,
    check_journal,
    journal_inputs,
    restore_world,
    usable_snapshot,
    verification_records,
)
from ..runtime.pipeline import Pipeline, config_from_meta, run_config
from ..world import WorldModel
from .render import victims_map_png
from .state import ConsoleState

__all__ = [
    "EXPORT_TYPES",
    "config_from_meta",
    "export_files",
    "export_run",
    "victims_list",
    "write_export",
]

#: Object types that are exported as victims (with the default ``operator.confirm``;
#: :func:`victims_list` takes the config's).
EXPORT_TYPES = ("victim", "verified_victim")
CSV_COLUMNS = (
    "id",
    "type",
    "x",
    "y",
    "z",
    "probability",
    "verified_by",
    "verified_at",
    "verified_stamp",
    "first_seen",
    "last_seen",
    "tracks",
)


def _iso(wall_time: float | None) -> str | None:
    if wall_time is None:
        return None
    return dt.datetime.fromtimestamp(wall_time, dt.timezone.utc).isoformat(timespec="seconds")


def victims_list(
    objects: Sequence[Mapping[str, Any]], verifications: Sequence[Mapping[str, Any]],
    confirm: str = "verified_victim",
) -> list[dict[str, Any]]:
    """The exported rows: victim-typed objects with who verified them and when.

    Args:
        objects: Object dicts as :meth:`ConsoleState.object_dicts` gives them.
        verifications: :func:`~victimfusion.runtime.journal.verification_records`.
        confirm: The verification type that confirms a victim (the config's
            ``operator.confirm``).
    """
    added = {r["track_id"]: r for r in verifications if r["kind"] == "verification_add"}
    exported = ("victim", confirm)
    out = []
    for o in objects:
        if o["type"] not in exported:
            continue
        record = None
        for t in o["tracks"]:
            if t.startswith(f"{confirm}/") and t in added:
                record = added[t]
        by = None
        if record is not None:
            origin = str(record["origin"])
            by = "operator (console)" if origin.startswith("operator#") else f"stream ({origin})"
        x, y, z = o["position"]
        out.append(
            {
                "id": o["id"],
                "type": o["type"],
                "position": [x, y, z],
                "probability": o["probability"],
                "verified_by": by,
                "verified_at": _iso(record["wall_time"]) if record else None,
                "verified_stamp": record["stamp"] if record else None,
                "first_seen": o.get("first_seen"),
                "last_seen": o.get("last_seen"),
                "tracks": list(o["tracks"]),
                "color": o.get("color"),
            }
        )
    return out


def write_export(
    out_dir: str | Path,
    victims: Sequence[Mapping[str, Any]],
    grid: OccupancyGrid | None,
    paths: Mapping[str, Sequence[Sequence[float]]] | None = None,
    title: str = "Victims",
) -> dict[str, Path]:
    """Write ``victims.csv``, ``victims.json`` and ``victims.png`` (atomically); returns them."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for v in victims:
        x, y, z = v["position"]
        writer.writerow(
            [
                v["id"],
                v["type"],
                f"{x:.3f}",
                f"{y:.3f}",
                f"{z:.3f}",
                f"{v['probability']:.4f}",
                v["verified_by"] or "",
                v["verified_at"] or "",
                "" if v["verified_stamp"] is None else f"{v['verified_stamp']:.3f}",
                "" if v["first_seen"] is None else f"{v['first_seen']:.3f}",
                "" if v["last_seen"] is None else f"{v['last_seen']:.3f}",
                " ".join(v["tracks"]),
            ]
        )
    files = {name: out / name for name in ("victims.csv", "victims.json", "victims.png")}
    atomic_write_text(files["victims.csv"], buf.getvalue())
    features = [
        {
            "type": "Feature",
            "id": v["id"],
            "geometry": {"type": "Point", "coordinates": list(v["position"])},
            "properties": {k: val for k, val in v.items() if k not in ("position", "color")},
        }
        for v in victims
    ]
    document = {
        "type": "FeatureCollection",
        "crs": {"frame": "map", "units": "m", "note": "positions in the robot's map frame"},
        "features": features,
    }
    atomic_write_text(files["victims.json"], json.dumps(document, indent=2, allow_nan=False) + "\n")
    atomic_write_bytes(files["victims.png"], victims_map_png(grid, victims, paths, title))
    return files


def map_of(config: Config) -> OccupancyGrid | None:
    """The occupancy grid of the config's map for display, or None (no map, or an OctoMap)."""
    if config.map.file is None or config.map.kind != "grid":
        return None
    return OccupancyGrid.load(config.map.file)


def _counted(inputs, progress: Callable[[int], None] | None, every_s: float = 2.0):
    """``inputs``, calling ``progress(n)`` with the count so far at most every ``every_s``."""
    import time

    last = time.monotonic()
    for n, item in enumerate(inputs, 1):
        if progress is not None and time.monotonic() - last >= every_s:
            last = time.monotonic()
            progress(n)
        yield item


def export_run(run_dir: str | Path, out_dir: str | Path | None = None,
               progress: Callable[[int], None] | None = None) -> dict[str, Path]:
    """Rebuild a run from its journal and write its export (into ``run_dir/export``).

    ``progress(n)`` is told, every 2 s, how many journal entries have been replayed.

    Raises:
        JournalError: the folder has no readable journal, or it does not replay.
        ConfigError: the journal's config is not valid.
        GeometryError: the run's map cannot be loaded.
    """
    run_dir = Path(run_dir)
    if not (run_dir / JOURNAL_FILE).is_file():
        return export_files(run_dir, out_dir)
    config = run_config(run_dir)
    # every entry read first, as a resume does: a damaged journal is named (exit 2), also
    # when a snapshot after the damage would let the export skip the entries
    check_journal(run_dir)
    grid = map_of(config)
    state = ConsoleState(config, grid)
    world = WorldModel.from_config(config)
    snapshot = usable_snapshot(run_dir, config=config)
    after = 0
    if snapshot is not None:
        after, saved_world, extra = snapshot
        restore_world(world, saved_world)
        if extra is not None:
            state.load(extra)
    problems: list[str] = []
    Pipeline.for_stream(_counted(journal_inputs(run_dir, after=after), progress), world=world,
                        sinks=[state], report=problems.append).run()
    if problems:
        raise JournalError(f"{run_dir}: the journal does not replay: {problems[0]}")
    with state.lock:
        objects = state.object_dicts()
        paths = {k: list(p) for k, p in state.paths.items()}
    victims = victims_list(objects, verification_records(run_dir), config.operator.confirm)
    return write_export(out_dir or run_dir / "export", victims, grid, paths, title=str(run_dir))


def export_files(run_dir: str | Path, out_dir: str | Path | None = None) -> dict[str, Path]:
    """The export of a run folder without a journal (``run``, ``track``, ``replay``, ``live``):
    the victims of its objects.json, the map of its map.yaml, the path of its features.jsonl.

    Verifications in such a run came with the stream; there is no operator record of who
    made them, so ``verified_by`` says "stream".

    Raises:
        JournalError: the folder has no objects.json (it is not a run folder).
        ConfigError: its config.yaml is not valid.
    """
    from ..report.recording import sensor_paths

    run_dir = Path(run_dir)
    objects_file = run_dir / "objects.json"
    if not objects_file.is_file():
        raise JournalError(
            f"{run_dir}: neither {JOURNAL_FILE} nor objects.json; export takes the folder a "
            "run, track, replay, live or console command wrote"
        )
    try:
        objects = json.loads(objects_file.read_text())["objects"]
    except (ValueError, KeyError, TypeError) as exc:
        raise JournalError(f"{objects_file}: not an objects.json document: {exc}") from None
    config_file = run_dir / "config.yaml"
    config = load_config(config_file) if config_file.is_file() else load_config()
    map_file = run_dir / "map.yaml"
    grid = OccupancyGrid.load(map_file) if map_file.is_file() else map_of(config)
    rows = [{**o, "first_seen": None, "last_seen": None} for o in objects]
    confirm = config.operator.confirm
    victims = victims_list(rows, [], confirm)
    for v in victims:
        if v["type"] == confirm:
            v["verified_by"] = "stream"
    paths = sensor_paths(run_dir / "features.jsonl")
    return write_export(out_dir or run_dir / "export", victims, grid, paths, title=str(run_dir))

