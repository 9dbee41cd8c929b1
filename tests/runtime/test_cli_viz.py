"""`victimfusion run` with the scene outputs: run.mcap by default, --mcap/--no-mcap, --foxglove,
--rate, and a clear note or error without the viz extra."""

from __future__ import annotations

import json
import sys

import pytest
import typer
from typer.testing import CliRunner

from victimfusion.cli import app as victimfusion_app
from victimfusion.geometry.grid import OccupancyGrid

pytest.importorskip("foxglove", reason="needs the viz extra")
pytest.importorskip("mcap_protobuf", reason="needs mcap-protobuf-support (test extra)")

from .mcap_read import read_mcap  # noqa: E402


def _app() -> typer.Typer:
    return victimfusion_app


def _run(*args: str):
    return CliRunner().invoke(_app(), ["run", "ideal", "--seed", "3", *args])


def test_run_writes_run_mcap_in_the_run_folder(tmp_path):
    out = tmp_path / "run"
    result = _run("--out", str(out))
    assert result.exit_code == 0, result.output
    assert "run.mcap" in result.output
    messages, _ = read_mcap(out / "run.mcap")
    assert messages["/objects"][-1][1] == json.loads((out / "objects.json").read_text())
    ((_, grid),) = messages["/map"]  # the scenario's map, as saved in map.yaml
    saved = OccupancyGrid.load(out / "map.yaml")
    assert (grid.column_count, len(grid.data)) == (saved.width, saved.width * saved.height)
    assert grid.cell_size.x == pytest.approx(saved.resolution)
    frames = {t.child_frame_id for _, m in messages["/tf"] for t in m.transforms}
    assert {"kinect", "thermal"} <= frames
    assert not (out / "evidence").exists()  # the feature-level simulator has no images


def test_no_mcap_with_a_live_view_at_a_rate(tmp_path):
    out = tmp_path / "run"
    result = _run(
        "--out", str(out), "--no-mcap", "--foxglove", "--foxglove-port", "0", "--rate", "1000"
    )
    assert result.exit_code == 0, result.output
    assert "live view: ws://127.0.0.1:" in result.output
    assert (out / "objects.json").is_file() and not (out / "run.mcap").exists()


def test_mcap_to_a_chosen_file_and_conflicting_options(tmp_path):
    target = tmp_path / "elsewhere" / "scene.mcap"
    result = _run("--out", str(tmp_path / "run"), "--mcap", str(target))
    assert result.exit_code == 0, result.output
    assert target.is_file() and not (tmp_path / "run" / "run.mcap").exists()
    result = _run("--out", str(tmp_path / "r2"), "--mcap", str(target), "--no-mcap")
    assert result.exit_code == 2 and "--no-mcap" in result.output


def test_without_the_viz_extra_run_still_works_and_says_so(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "foxglove", None)  # as if not installed
    out = tmp_path / "run"
    result = _run("--out", str(out), "-q")
    assert result.exit_code == 0, result.output
    assert "run.mcap not written" in result.output
    assert "pip install 'victimfusion[viz]'" in result.output
    assert (out / "objects.json").is_file() and not (out / "run.mcap").exists()
    for args in (["--mcap", str(tmp_path / "x.mcap")], ["--foxglove"]):
        result = _run("--out", str(tmp_path / "r2"), *args)
        assert result.exit_code == 2, args
        assert "pip install 'victimfusion[viz]'" in result.output


def test_a_taken_port_exits_2_naming_the_option(tmp_path):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = _run("--out", str(tmp_path / "run"), "--foxglove", "--foxglove-port", str(port))
    assert result.exit_code == 2
    assert f"127.0.0.1:{port}" in result.output and "--foxglove-port" in result.output
    assert not (tmp_path / "run" / "run.mcap.part").exists()  # the MCAP was never opened
