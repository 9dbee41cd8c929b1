"""``run.mcap``: the run as one MCAP file that opens in Foxglove (thesis 5.5.4).

    sinks = [McapWriter(out_dir / "run.mcap", grid=grid)]
    run(source, world, sinks)

The channels are those of :class:`~victimfusion.runtime.scene.SceneSink`
(map, tf, track and object markers per type, annotated images, the objects
and tracks tables as JSON with their schemas), written by foxglove-sdk's MCAP
writer (protobuf Foxglove schemas, zstd chunks of 1 MiB) as the run goes on,
so memory stays bounded however long the run. The file is written as
``<name>.part`` and renamed when the run finishes (also after Ctrl-C), so a
``run.mcap`` is always a complete file. Needs ``pip install 'victimfusion[viz]'``.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any

from ..geometry.grid import OccupancyGrid
from .scene import SceneSink

__all__ = ["McapWriter"]


class McapWriter(SceneSink):
    """Writes the run's scene to an MCAP file.

    Args:
        path: The MCAP file (its folder is created); an existing file is
            replaced when the run finishes.
        grid: A map to write at the start (see :class:`SceneSink`).
        image_format: ``jpeg`` or ``png`` for the annotated images.

    Raises:
        VizUnavailable: foxglove-sdk is not installed.
    """

    what = "the MCAP output (--mcap)"

    def __init__(
        self,
        path: str | Path,
        grid: OccupancyGrid | None = None,
        image_format: str = "jpeg",
    ) -> None:
        super().__init__(grid=grid, image_format=image_format)
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self._writer: Any = None

    def open(self, context: Any) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = self._fg.open_mcap(self.part, allow_overwrite=True, context=context)

    def close(self) -> None:
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.close()
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.part)
            raise
        os.replace(self.part, self.path)
