"""Every example of README.md and docs/ runs as printed.

The convention (docs/getting-started.md, "Development"):

- every ```python block runs; the blocks of one page run in order, in one
  interpreter, in a fresh folder (later blocks may use what earlier ones made);
- every ```bash block runs in bash (``set -euo pipefail``) in that folder, after
  the page's python blocks, with ``victimfusion`` on the PATH (so a runnable
  shell example is a ```bash block, and it must be cheap);
- a ```yaml block whose first line is ``# NAME.yaml...`` is written to that
  folder as NAME.yaml first, so the page's commands can use it; every other
  ```yaml block must at least be valid YAML;
- ```text, ```sh and ```console blocks are shown, never run (a robot, a ROS 2
  system, minutes of time);
- every ```json block is valid JSON; an object of message keys only (a
  FeatureBatch or a Verification) must be a valid message.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
FILE_HEADER = re.compile(r"^# ([\w.-]+\.ya?ml)\b")


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def blocks(page: Path) -> list[tuple[str, str]]:
    """(language, code) of every fenced block of a page."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(page.read_text(encoding="utf-8"))]


def _runnable(page: Path) -> bool:
    return any(lang in ("python", "bash") for lang, _ in blocks(page))


def _env(tmp: Path) -> dict[str, str]:
    """The environment of an example: victimfusion importable and on the PATH."""
    env = dict(os.environ)
    src = str(ROOT / "src")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH")) if p)
    bin_dir = tmp / ".bin"
    bin_dir.mkdir()
    shim = bin_dir / "victimfusion"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m victimfusion "$@"\n')
    shim.chmod(0o755)
    # python3 in an example is this interpreter, whichever the PATH finds first
    (bin_dir / "python3").symlink_to(sys.executable)
    env["PATH"] = os.pathsep.join([str(bin_dir), env.get("PATH", "")])
    env["NO_COLOR"] = "1"
    env["COLUMNS"] = "120"
    return env


def _run(cmd: list[str], tmp: Path, env: dict[str, str], what: str) -> None:
    done = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (
        f"{what} failed (exit {done.returncode}):\n--- stdout\n{done.stdout[-4000:]}"
        f"\n--- stderr\n{done.stderr[-4000:]}"
    )


@pytest.mark.parametrize(
    "page", [p for p in pages() if _runnable(p)], ids=lambda p: str(p.relative_to(ROOT))
)
def test_page_examples_run(page: Path, tmp_path: Path) -> None:
    env = _env(tmp_path)
    python, shell = [], []
    for lang, code in blocks(page):
        header = FILE_HEADER.match(code)
        if lang == "yaml" and header:
            (tmp_path / header.group(1)).write_text(code, encoding="utf-8")
        elif lang == "python":
            python.append(code)
        elif lang == "bash":
            shell.append(code)
    name = page.relative_to(ROOT)
    if python:
        script = tmp_path / "example.py"
        script.write_text("\n\n".join(python), encoding="utf-8")
        _run([sys.executable, str(script)], tmp_path, env, f"{name}: the python examples")
    for i, code in enumerate(shell):
        _run(["bash", "-euo", "pipefail", "-c", code], tmp_path, env,
             f"{name}: shell example {i + 1}:\n{code}")


@pytest.mark.parametrize("page", pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_yaml_examples_parse(page: Path) -> None:
    for lang, code in blocks(page):
        if lang == "yaml":
            yaml.safe_load(code)  # raises on a broken example


def test_the_harness_finds_the_examples() -> None:
    """The fence pattern sees the README's example (a harness that finds none passes all)."""
    langs = [lang for lang, _ in blocks(ROOT / "README.md")]
    assert "python" in langs and "bash" in langs


def test_readme_is_an_onboarding_page() -> None:
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines; the manual lives in docs/"
    text = "\n".join(lines)
    # the two commands it opens with
    assert "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/victimfusion run" in text
    assert "bash .ci/run" in text


def test_readme_links_resolve() -> None:
    """The README's relative links name files of the repository (GitHub renders them)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    assert targets, "the README links into docs/"
    missing = [t for t in targets if "://" not in t and not (ROOT / t).exists()]
    assert not missing, f"README.md links to missing files: {missing}"


def _json_values(code: str) -> list:
    import json

    decoder, values, i = json.JSONDecoder(), [], 0
    while i < len(code):
        if code[i].isspace():
            i += 1
            continue
        value, i = decoder.raw_decode(code, i)
        values.append(value)
    return values


#: The top-level keys of a FeatureBatch and of a Verification message (messages.py).
MESSAGE_KEYS = {"stamp", "detector", "feature_type", "sensor", "p_seen", "p_unseen",
                "features", "verification"}


def _is_message(value: object) -> bool:
    """A message example, not another document (a bus request around one, a reply)."""
    return (isinstance(value, dict) and ("features" in value or "verification" in value)
            and set(value) <= MESSAGE_KEYS)


@pytest.mark.parametrize("page", pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_json_examples_parse_and_messages_validate(page: Path) -> None:
    from victimfusion import parse_message

    for lang, code in blocks(page):
        if lang != "json":
            continue
        for value in _json_values(code):  # raises on broken JSON
            if _is_message(value):
                parse_message(value)  # a MessageError names the field


def test_the_message_examples_are_checked() -> None:
    codes = [c for lang, c in blocks(ROOT / "docs/reference/messages.md") if lang == "json"]
    messages = [v for c in codes for v in _json_values(c) if _is_message(v)]
    assert len(messages) >= 3
