"""Logging what the cores report: levels chosen at run time, repeats rate-limited."""
from __future__ import annotations

import time


def log_at(logger, level: str, message: str) -> None:
    """Log ``message`` at ``level`` (rclpy refuses one call site logging at two levels)."""
    if level == 'error':
        logger.error(message)
    elif level == 'warning':
        logger.warning(message)
    else:
        logger.info(message)


class RateLimitedLog:
    """Log a repeated message at most once per ``period_s`` (wall time), counting the rest."""

    def __init__(self, logger, period_s: float = 2.0) -> None:
        self._logger = logger
        self._period = period_s
        self._last: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def __call__(self, key: str, message: str, level: str = 'warning') -> None:
        self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self._period:
            self._last[key] = now
            suffix = f' ({self.counts[key]} so far)' if self.counts[key] > 1 else ''
            log_at(self._logger, level, message + suffix)
