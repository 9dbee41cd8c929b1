"""The fault suite (issue 26): what an adversary, a buggy peer or a crash would do.

Groups, one module each:

* ``test_bus_garbage.py``      malformed bus messages to a live world node (in one
  process and over real Zenoh on loopback), a detector node's frame descriptions,
  verifications that are not ones, a sequence gap of 10^12 frames;
* ``test_console_requests.py`` the console's HTTP API: media types, origins, tokens,
  strict bodies, stamps, malformed requests, random requests, and a cross-origin
  ``no-cors`` POST from real Chromium;
* ``test_broken_recordings.py`` broken messages in rosbags-written bags, and mutated
  messages straight into the decode layer;
* ``test_config_faults.py``  wrong-typed values, NaN/inf, huge ints, unknown keys, non-mapping
  and non-YAML documents in both profiles and the built-in scenarios (and
  ``tests/test_fuzz.py``, hypothesis; its long mode is the same switch);
* ``test_journal_faults.py`` flipped bytes, truncation, entries not JSON or missing, meta of
  wrong types, a killed run without its WAL, then the documented resume and the
  command line.

Default: a few hundred cases per group (the whole suite stays short). Long mode,
``VICTIMFUSION_FUZZ_LONG=1`` or ``pytest --fuzz-long tests/fuzz``: at least 10 000
cases per group. Each group counts its outcomes and fails on any crash, silent
acceptance, loss or hang; with ``VICTIMFUSION_FUZZ_REPORT=FILE`` one JSON line per
group is appended to FILE.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from dataclasses import dataclass, field

import pytest


def long_mode() -> bool:
    """The long mode (>= 10 000 cases per group); read when asked, since ``--fuzz-long``
    sets the variable after this file is imported."""
    return os.environ.get("VICTIMFUSION_FUZZ_LONG", "") not in ("", "0")


def cases(short: int, long: int = 10_000) -> int:
    """How many cases a group runs in this mode."""
    return long if long_mode() else short


#: What must never happen (issue 26): each is counted, and each must stay 0.
FAILURES = ("crashes", "silent_acceptances", "losses", "hangs")


@dataclass
class Tally:
    """The outcomes of one group: ``rejected`` (a named error / 4xx / counted drop),
    ``accepted`` (valid input taken as documented), and the failures."""

    group: str
    counts: Counter = field(default_factory=Counter)
    examples: dict[str, list[str]] = field(default_factory=dict)

    def add(self, outcome: str, example: str = "") -> None:
        self.counts[outcome] += 1
        if outcome in FAILURES and len(self.examples.setdefault(outcome, [])) < 5:
            self.examples[outcome].append(example[:300])

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def check(self) -> None:
        """Report the tally; fail when any failure was counted."""
        line = {"group": self.group, "cases": self.total, "long": long_mode(),
                **{k: self.counts.get(k, 0) for k in ("rejected", "accepted", *FAILURES)}}
        path = os.environ.get("VICTIMFUSION_FUZZ_REPORT")
        if path:
            with open(path, "a", encoding="utf-8") as f:
                f.write(json.dumps(line) + "\n")
        print(json.dumps(line))
        bad = {k: self.examples.get(k) for k in FAILURES if self.counts.get(k)}
        assert not bad, f"{self.group}: {bad}"


@pytest.fixture
def tally(request: pytest.FixtureRequest) -> Tally:
    return Tally(request.node.name)
