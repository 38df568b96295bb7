"""ROS domain ids reserved per run, so that graphs started at the same time on one machine
(the test suite, ``fmfc table``, another session's runs) never share one and never hear
each other.

A reservation is an exclusive ``flock`` on ``<tmp>/fmfc_ros-domains/<id>.lock``: the
kernel drops it when the process ends, however it ends, so a crashed run never leaves an
id taken. Ids 1..199 are used (0 is everyone's default; Fast DDS's port formula allows
up to 232). No ROS here.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from fmfc_ros.params.spec import Spec

FIRST_ID, LAST_ID = 1, 199
#: The largest domain id Fast DDS can give ports to (its port formula, 7400 + 250 * id + ...,
#: stays below 65536); a larger one only fails inside every participant, with an RTPS error.
MAX_DOMAIN_ID = 232
#: ``fmfc launch --domain-id``.
DOMAIN_ID_SPEC = Spec('domain_id', 'int', 'ROS_DOMAIN_ID of a graph (Fast DDS has no ports '
                      'for a larger one)', low=0, high=MAX_DOMAIN_ID)


def checked_domain_id(domain_id: int) -> int:
    """``domain_id`` if Fast DDS can take it, else ParameterError with the range."""
    return DOMAIN_ID_SPEC.check(domain_id, 'ROS_DOMAIN_ID')


def lock_directory() -> Path:
    path = Path(os.environ.get('FMFC_DOMAIN_LOCK_DIR') or tempfile.gettempdir()) / 'fmfc_ros-domains'
    path.mkdir(parents=True, exist_ok=True)
    return path


@dataclass
class DomainReservation:
    domain_id: int
    _file: IO

    def release(self) -> None:
        if not self._file.closed:
            fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()

    def __enter__(self) -> 'DomainReservation':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


class NoDomainFree(RuntimeError):
    pass


def reserve_domain() -> DomainReservation:
    """The first free id, searched from a per-process offset (fewer collisions to skip)."""
    directory = lock_directory()
    count = LAST_ID - FIRST_ID + 1
    offset = (os.getpid() * 37) % count
    for k in range(count):
        domain = FIRST_ID + (offset + k) % count
        f = open(directory / f'{domain}.lock', 'a')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        return DomainReservation(domain, f)
    raise NoDomainFree(f'every ROS domain id {FIRST_ID}..{LAST_ID} is reserved on this machine '
                       f'(lock files in {directory})')


_process_reservation: DomainReservation | None = None


def process_domain_id() -> int:
    """An id reserved for the rest of this process's life (benchmarks and scripts that
    start graphs one after another on the same domain)."""
    global _process_reservation
    if _process_reservation is None:
        _process_reservation = reserve_domain()
    return _process_reservation.domain_id
