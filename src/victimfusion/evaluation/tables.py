"""The evaluation as tables shaped like the thesis' Tables 6.1-6.14.

:func:`tables` turns an ``evaluation.json`` document into a list of
:class:`Table` (title, header, rows of strings); :func:`to_markdown` renders
them as Markdown (``evaluation.md``), the HTML report renders the same tables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Table", "fmt_metres", "fmt_rate", "tables", "to_markdown"]


@dataclass(frozen=True)
class Table:
    """One table: a title (e.g. "Detection Rates"), its header and rows of cell strings."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


def fmt_rate(value: float | None) -> str:
    """A rate as the thesis prints it (4 significant digits); "*" when undefined (N = 0)."""
    if value is None or not math.isfinite(value):
        return "*"
    if value in (0.0, 1.0):
        return str(int(value))
    return f"{value:.4g}"


def fmt_metres(value: float | None) -> str:
    """A length in metres, or "-" when there is none."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.5g} m"


def victim_table(evaluation: Mapping[str, Any]) -> Table | None:
    """What a rescue team counts first: false, missed and duplicate victims (None without)."""
    v = evaluation.get("victims")
    if not v:
        return None
    def ids(key: str) -> str:
        return f" ({', '.join(v[key])})" if v[key] else ""

    missed = ", ".join(
        f"{m['name']}" + ("" if m["detectable"] else " (never detectable)") for m in v["missed"]
    )
    return Table(
        "Victims",
        ("false victims", "missed victims", "of them detectable", "duplicates", "found", "true"),
        (
            (
                str(v["false_victims"]) + ids("false_victim_ids"),
                str(v["missed_victims"]) + (f" ({missed})" if missed else ""),
                str(v["missed_detectable_victims"]),
                str(v["duplicate_victims"]) + ids("duplicate_victim_ids"),
                str(v["found_victims"]),
                str(v["true_victims"]),
            ),
        ),
    )


def tables(evaluation: Mapping[str, Any]) -> list[Table]:
    """The evaluation's tables: the victims first, then the thesis' (6.1, 6.2, 6.7, 6.3, 6.4)."""
    first = victim_table(evaluation)
    out = [] if first is None else [first]
    out += [
        Table(
            "Detection Rates",
            ("Detector", "P", "N", "TP", "FP", "TN", "FN", "P_TP", "P_TN"),
            tuple(
                (
                    r["label"],
                    *(str(r[k]) for k in ("P", "N", "TP", "FP", "TN", "FN")),
                    fmt_rate(r["P_TP"]),
                    fmt_rate(r["P_TN"]),
                )
                for r in evaluation["detection_rates"]
            ),
        ),
        Table(
            "Standard Deviation of Position and Radius",
            ("Detector", "σ_X", "σ_Y", "σ_Z", "σ_radius", "features", "outliers"),
            tuple(
                (
                    r["label"],
                    fmt_metres(r["sigma_x"]),
                    fmt_metres(r["sigma_y"]),
                    fmt_metres(r["sigma_z"]),
                    fmt_metres(r["sigma_radius"]),
                    str(r["n"]),
                    str(r["outliers"]),
                )
                for r in evaluation["noise"]
            ),
        ),
        Table(
            "Position Error",
            ("Objects", "X", "Y", "Z", "Distance", "found as"),
            tuple(
                (
                    e["object"],
                    fmt_metres(e["x"]),
                    fmt_metres(e["y"]),
                    fmt_metres(e["z"]),
                    fmt_metres(e["distance"]),
                    "missing" if e["found"] is None else f"{e['found']} ({e['found_type']})",
                )
                for e in evaluation["position_errors"]
            ),
        ),
        Table(
            "Feature Tracks",
            ("Tracks", "N_correct", "N_false", "N_missing"),
            tuple(
                (r["label"], str(r["correct"]), str(r["false"]), str(r["missing"]))
                for r in evaluation["tracks"]
            ),
        ),
        Table(
            "Objects",
            ("Objects", "N_correct", "N_false", "N_missing", "N_wrong type"),
            tuple(
                (
                    r["label"],
                    str(r["correct"]),
                    str(r["false"]),
                    str(r["missing"]),
                    str(r["wrong_type"]),
                )
                for r in evaluation["objects"]
            ),
        ),
    ]
    return out


def _md_row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def to_markdown(evaluation: Mapping[str, Any]) -> str:
    """``evaluation.md``: a heading and the tables of :func:`tables`."""
    lines = [f"# Evaluation of `{evaluation.get('scenario')}` (seed {evaluation.get('seed')})", ""]
    v = evaluation.get("victims")
    if v:
        lines += [
            f"**{v['false_victims']} false victims, {v['missed_detectable_victims']} missed "
            f"detectable victims** ({v['missed_victims']} missed in all, "
            f"{v['duplicate_victims']} duplicates; {v['found_victims']} of "
            f"{v['true_victims']} victims found). Profile `{evaluation.get('profile')}`.",
            "",
        ]
    frames = evaluation.get("frames") or {}
    if frames:
        cycles = ", ".join(f"{s}: {n} cycles" for s, n in frames.items())
        lines += [
            f"Simulated {evaluation.get('duration') or 0.0:.1f} s; {cycles}. "
            f"Matching distance {evaluation['match_distance']} m, outliers beyond "
            f"{evaluation['outlier_distance']} m.",
            "",
        ]
    for table in tables(evaluation):
        lines += [
            f"## {table.title}",
            "",
            _md_row(table.header),
            _md_row(["---"] * len(table.header)),
        ]
        lines += [_md_row(r) for r in table.rows]
        lines.append("")
    return "\n".join(lines)
