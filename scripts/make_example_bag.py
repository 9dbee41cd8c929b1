"""Write small synthetic robot recordings to try ``victimfusion replay`` on.

    python scripts/make_example_bag.py [OUT_DIR]     (default: runs/example-recordings/)

writes ``OUT_DIR/robot.bag`` (ROS 1), ``OUT_DIR/robot_sqlite3/`` (ROS 2, sqlite3
storage), ``OUT_DIR/robot_mcap/`` (ROS 2, MCAP storage) and ``OUT_DIR/robot.mcap``
(the same MCAP file alone). A robot drives past a wall with a victim's face and
a 37 °C heat blob, a hole and a QR sheet, then stands while a box slides in
front of the wall (:mod:`victimfusion.sim.recordings` makes them). Needs
the ``demo`` extra (rosbags, scikit-image, segno); ``victimfusion demo`` writes the same.

Then::

    victimfusion replay --list OUT_DIR/robot.bag
    victimfusion replay OUT_DIR/robot.bag --out runs/robot
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from victimfusion.sim.recordings import write_recording  # noqa: E402


def main(argv: list[str]) -> None:
    out = Path(argv[0]) if argv else Path("runs/example-recordings")
    out.mkdir(parents=True, exist_ok=True)
    targets = {"ros1": out / "robot.bag", "sqlite3": out / "robot_sqlite3",
               "mcap": out / "robot_mcap"}
    for storage, path in targets.items():
        if path.is_dir():
            shutil.rmtree(path)
        truth = write_recording(path, storage)
        print(f"{path}: {truth.frames} RGB-D and {truth.frames} thermal frames "
              f"({', '.join(sorted(truth.topics.values()))})")
    plain = out / "robot.mcap"
    shutil.copy(next(targets["mcap"].glob("*.mcap")), plain)
    print(f"{plain}: the MCAP file alone (a plain MCAP with ROS 2 messages)")
    print(f"truth: face (victim) at {truth.face}, hole at {truth.hole}, "
          f"QR {truth.qr_text!r} at {truth.qr}")


if __name__ == "__main__":
    main(sys.argv[1:])
