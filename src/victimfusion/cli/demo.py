"""``victimfusion demo``: write a small robot recording to try ``replay`` and the console on.

A robot drives past a wall with a person's face (37 °C in the thermal image), a
hole and a QR sheet, then stands while a box slides in front of the wall
(:mod:`victimfusion.sim.recordings` makes it). Four seconds, RGB-D at 10 Hz and
thermal, /tf, /tf_static and /map, on the topics the default ``sensors:`` config
knows. Needs ``pip install 'victimfusion[demo]'`` (rosbags, scikit-image, segno).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import typer

from .common import fail, out

__all__ = ["FORMATS", "demo", "write_demo"]

#: The recording formats ``demo`` writes: name -> (path inside the folder, storage).
FORMATS: dict[str, tuple[str, str]] = {
    "mcap": ("robot_mcap", "mcap"),        # ROS 2 bag, MCAP storage
    "sqlite3": ("robot_sqlite3", "sqlite3"),  # ROS 2 bag, sqlite3 storage
    "ros1": ("robot.bag", "ros1"),          # ROS 1 bag
}


def write_demo(folder: Path, formats: list[str]) -> dict[str, Path]:
    """Write the demo recording in each of ``formats`` into ``folder``; their paths.

    Raises:
        typer.Exit: an extra is missing (exit 2, with the install line).
    """
    try:
        import rosbags  # noqa: F401
        import segno  # noqa: F401
        import skimage  # noqa: F401
    except ImportError as exc:
        raise fail(f"demo needs {exc.name}: pip install 'victimfusion[demo]'") from None
    from ..sim.recordings import write_recording

    folder.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    for name in formats:
        sub, storage = FORMATS[name]
        path = folder / sub
        if path.is_dir():
            shutil.rmtree(path)
        write_recording(path, storage)
        written[name] = path
    if "mcap" in written:  # the MCAP file alone: a plain MCAP with ROS 2 messages
        shutil.copy(next(written["mcap"].glob("*.mcap")), folder / "robot.mcap")
    return written


def demo(
    out_dir: Path = typer.Argument(
        Path("runs/demo-recording"), help="Folder to write the recording(s) into."
    ),
    formats: list[str] = typer.Option(
        ["mcap"], "--format", "-f",
        help="mcap (ROS 2 bag, MCAP storage), sqlite3 (ROS 2 bag) or ros1; repeat for several.",
    ),
) -> None:
    """Write a small robot recording (a victim, a hole, a QR sheet, a moving box) to replay."""
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise fail(f"--format {bad[0]!r}: accepted: {', '.join(FORMATS)}")
    written = write_demo(out_dir, list(dict.fromkeys(formats)))
    from ..sim.recordings import Truth

    truth = Truth()
    for name, path in written.items():
        out.print(f"{path}  ({name})", highlight=False, markup=False)
    first = next(iter(written.values()))
    out.print(
        f"A robot drives past a wall for {truth.drive_s:.0f} s, then stands for "
        f"{truth.stand_s:.0f} s. On the wall: a person's face at {truth.face} (victim), a hole "
        f"at {truth.hole}, a QR sheet {truth.qr_text!r} at {truth.qr}; a box slides in front "
        "of it (motion).\n"
        "Next:\n"
        f"  victimfusion replay {first} --out runs/demo            # the objects it finds\n"
        f"  victimfusion replay {first} --console --rate 0.5        # decide on them in a browser",
        highlight=False, markup=False,
    )
