"""What every fault case returns: one row of the campaign's table."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Row:
    case: str                       # short name, e.g. "kill_fixture"
    injected: str                   # what was done to the cell, in words
    outcome: str = "not run"        # what the cell did, with the measured figures
    failures: list[str] = field(default_factory=list)   # each failed trial or sample, named
    ok: bool = False                # the expected behaviour held
