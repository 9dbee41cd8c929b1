"""The fault suite's switches and its tally (see tests/fuzz/README in the module docstrings).

Default: a few hundred cases per group (the whole suite stays short). Long mode,
``VICTIMFUSION_FUZZ_LONG=1`` or ``pytest --fuzz-long tests/fuzz``: at least 10 000
cases per group. Each group counts its outcomes; with ``VICTIMFUSION_FUZZ_REPORT=FILE``
one JSON line per group is appended to FILE (the figures of the report).
"""

from __future__ import annotations

import json
import os
from collections import Counter
from dataclasses import dataclass, field

import pytest

#: The long mode: >= 10 000 cases per group.
LONG = os.environ.get("VICTIMFUSION_FUZZ_LONG", "") not in ("", "0")


def cases(short: int, long: int = 10_000) -> int:
    """How many cases a group runs in this mode."""
    return long if LONG else short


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
        line = {"group": self.group, "cases": self.total, "long": LONG,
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
