"""The runtime: one loop from sources through the world model to sinks (DESIGN.md).

* :func:`run` — the loop, with the skip-bad-input-and-report policy.
* Sources yield :class:`Input`: :class:`JsonlSource` (JSON lines), the
  simulator (:func:`victimfusion.sim.runs.simulator_inputs`), recordings
  (:class:`victimfusion.runtime.recording.RecordingSource`, needs
  ``victimfusion[ros]``); :func:`victimfusion.runtime.pacing.paced` plays any
  of them at a multiple of real time.
* Sinks get :class:`~victimfusion.world.Update` events: :class:`ResultFiles`
  (tracks.json, objects.json, manifest.json, atomically), :class:`JsonlWriter`
  (features.jsonl), the MCAP writer (:mod:`.mcap_out`), the live Foxglove
  server (:mod:`.foxglove_out`), the evidence strips (:mod:`.evidence`),
  :class:`~victimfusion.runtime.journal.Journal` (every accepted input in
  SQLite, for ``--resume``).
* Source wrappers: :func:`~victimfusion.runtime.pacing.paced` (at a multiple of
  real time, from the stamps), :func:`~victimfusion.runtime.merge.with_operator`
  (the operator's messages from another thread, e.g. the console's web server,
  merged in).
"""

from .files import (
    ResultFiles,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    read_result_set,
    write_result_set,
)
from .journal import Journal, JournalError, Snapshots, journal_inputs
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
from .merge import OperatorInbox, with_operator
from .pacing import Pacer, paced

__all__ = [
    "EXAMPLE_STREAM",
    "Input",
    "JsonlSource",
    "Journal",
    "JournalError",
    "JsonlWriter",
    "OperatorInbox",
    "Pacer",
    "ResultFiles",
    "RunStats",
    "Sink",
    "Snapshots",
    "SourceError",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "jsonl_line",
    "read_messages",
    "read_result_set",
    "write_result_set",
    "journal_inputs",
    "paced",
    "run",
    "sniff_format",
    "with_operator",
]
