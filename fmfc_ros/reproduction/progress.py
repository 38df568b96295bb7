"""A progress line for batches of runs: which are running, how many are done, time left."""
from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f'{seconds // 60}:{seconds % 60:02d}'


class Progress:
    def __init__(self, total: int, stream: TextIO | None = None, label: str = 'runs',
                 width: int = 24) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.label = label
        self.width = width
        self.done = 0
        self.running: list[str] = []
        self.start = time.monotonic()
        self._lock = threading.Lock()
        self._tty = hasattr(self.stream, 'isatty') and self.stream.isatty()

    def started(self, name: str) -> None:
        with self._lock:
            self.running.append(name)
            self._show()

    def finished(self, name: str, note: str = '') -> None:
        with self._lock:
            if name in self.running:
                self.running.remove(name)
            self.done += 1
            self._show(note=f'{name} {note}'.strip())

    def line(self) -> str:
        elapsed = time.monotonic() - self.start
        filled = int(self.width * self.done / max(self.total, 1))
        bar = '#' * filled + '.' * (self.width - filled)
        left = (elapsed / self.done * (self.total - self.done)) if self.done else None
        eta = f', about {_clock(left)} left' if left is not None and self.done < self.total else ''
        running = f'; running {", ".join(self.running)}' if self.running else ''
        return (f'[{bar}] {self.done}/{self.total} {self.label}, {_clock(elapsed)} elapsed'
                f'{eta}{running}')

    def _show(self, note: str = '') -> None:
        text = self.line()
        if self._tty:
            self.stream.write('\r\033[K' + text + ('\n' if self.done == self.total else ''))
        else:
            self.stream.write((f'{note}: ' if note else '') + text + '\n')
        self.stream.flush()
