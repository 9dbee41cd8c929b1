"""The documentation builds with ``mkdocs build --strict``: a broken link, a missing
page in the nav's links, a bad mkdocstrings reference or a generator error fails."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _need(module: str) -> None:
    # CI (.ci/run installs the docs extra) must build them; elsewhere say what is missing
    if os.environ.get("CI"):
        __import__(module)
    else:
        pytest.importorskip(module, reason="pip install -e '.[docs]'")


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        _need(module)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT / "src"), env.get("PYTHONPATH"))
                                        if p)
    env["NO_MKDOCS_2_WARNING"] = "1"
    site = tmp_path / "site"
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stderr[-6000:]}"
    for page in ("index.html", "reference/configuration/index.html", "reference/cli/index.html",
                 "reference/scenario/index.html", "reference/api/index.html"):
        assert (site / page).is_file(), f"{page} was not built"
    config_page = (site / "reference/configuration/index.html").read_text(encoding="utf-8")
    assert "feature_types.<wbr>&lt;name&gt;.<wbr>new_track_score" in config_page
    cli_page = (site / "reference/cli/index.html").read_text(encoding="utf-8")
    assert "victimfusion replay" in cli_page and "--checkpoint" in cli_page
    # offline: no web fonts, no script or style from a CDN
    index = (site / "index.html").read_text(encoding="utf-8")
    assert "fonts.googleapis.com" not in index and "fonts.gstatic.com" not in index
