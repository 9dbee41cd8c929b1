"""The runnable example of docs/concepts/components.md runs and prints what the page says."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "concepts" / "components.md"


def test_the_components_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", PAGE.read_text("utf-8"), flags=re.S)
    example = next(b for b in blocks if "@POSITION.register" in b)
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    out = subprocess.run(
        [sys.executable, "-c", example], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    first, second = out.stdout.splitlines()
    assert first == "face/1 [1.25, 0.0, 0.3]"
    assert second == (
        "robot.yaml: feature_types.face.position.ewma.alpha = true: Input should be a valid number"
    )
