"""Where and how commands write their results: run folders and JSON documents."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any


def default_run_dir(kind: str) -> Path:
    """A new folder name under ``runs/`` for a command's output: ``runs/<kind>-<time>``."""
    base = Path("runs") / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


def write_json(path: Path, document: dict[str, Any]) -> None:
    """Write a JSON document, indented, with a final newline."""
    path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
