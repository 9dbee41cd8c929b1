"""The runtime: one loop from sources through the world model to sinks (DESIGN.md).

* :func:`run` — the loop, with the skip-bad-input-and-report policy.
* Sources yield :class:`Input`: :class:`JsonlSource` (JSON lines), the
  simulator (:func:`victimfusion.sim.commands.simulator_inputs`), recordings
  (:class:`victimfusion.runtime.recording.RecordingSource`, needs
  ``victimfusion[ros]``); :func:`victimfusion.runtime.pacing.paced` plays any
  of them at a multiple of real time.
* Sinks get :class:`~victimfusion.world.Update` events: :class:`ResultFiles`
  (tracks.json, objects.json, manifest.json, atomically), :class:`JsonlWriter`
  (features.jsonl), the MCAP writer (:mod:`.mcap_out`), the live Foxglove
  server (:mod:`.foxglove_out`), the evidence strips (:mod:`.evidence`).
"""

from .files import ResultFiles, atomic_write_bytes, atomic_write_json, atomic_write_text
from .jsonl import (
    EXAMPLE_STREAM,
    JsonlSource,
    JsonlWriter,
    SourceError,
    jsonl_line,
    read_messages,
    sniff_format,
)
from .loop import Input, RunStats, Sink, run

__all__ = [
    "EXAMPLE_STREAM",
    "Input",
    "JsonlSource",
    "JsonlWriter",
    "ResultFiles",
    "RunStats",
    "Sink",
    "SourceError",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "jsonl_line",
    "read_messages",
    "run",
    "sniff_format",
]
