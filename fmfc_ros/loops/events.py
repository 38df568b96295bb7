"""What a loop has to say: the shells log it (rate-limited by kind), the engine counts it."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class LoopEvent:
    level: str                 # 'info' | 'warning' | 'error'
    message: str
    #: Repeated kinds (refused inputs, late partners) carry a key: the node logs them at
    #: most once per 2 s with a running count. One-off events (failsafe on/off) have none.
    key: str | None = None


@dataclass
class EventLog:
    """Events since the shell last drained them, and how many inputs were refused."""

    pending: list[LoopEvent] = field(default_factory=list)
    refused: int = 0

    def info(self, message: str, key: str | None = None) -> None:
        self.pending.append(LoopEvent('info', message, key))

    def warning(self, message: str, key: str | None = None) -> None:
        self.pending.append(LoopEvent('warning', message, key))

    def error(self, message: str, key: str | None = None) -> None:
        self.pending.append(LoopEvent('error', message, key))

    def refuse(self, message: str, key: str) -> None:
        """An input the loop did not use (counted: the engine's ``rejected_inputs``)."""
        self.refused += 1
        self.warning(message, key)

    def drain(self) -> list[LoopEvent]:
        out, self.pending = self.pending, []
        return out
