"""Fast DDS shared-memory ports that would hang every new participant, found and removed.

With ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps (Jazzy) gives every
participant Fast DDS's shared-memory transport, whatever the XML profile says. The package's
own participants listen over UDP only (config/fastdds.xml), but any other one (a user's
node, a test's rclpy probe) listens on shared-memory ports: files in /dev/shm named
``fastrtps_port<N>``, machine-wide (7000, 7001, ... whatever the domain, and 7400 + 250 *
domain + ... per domain). A process killed between creating such a file and sizing it
leaves it zero bytes long, and every later participant that opens port N waits for it to be
sized, for ever, inside ``rclpy.create_node`` (boost.interprocess's
``managed_open_or_create_impl`` spin wait; measured here: SIGTERM does not end it). One
such file ended a CI run: every graph test after it hung until its time-out.

A port file is sized microseconds after it is created, so a zero-length one older than a
few seconds has no creator left: removing it is what Fast DDS would need and cannot do.
The package calls :func:`heal` before each participant it creates (nodes, bag play, tests).
"""
from __future__ import annotations

import os
import re
import sys
import time
from pathlib import Path

SHM_DIR = Path('/dev/shm')
#: A port segment's own file (not its ``_el`` lock file or its ``sem.`` mutex).
PORT_FILE = re.compile(r'fastrtps_port\d+')
#: Younger zero-length files may still be sized by their creator: left alone.
MIN_AGE_S = 5.0


def stale_port_files(shm_dir: Path = SHM_DIR, min_age_s: float = MIN_AGE_S,
                     now_s: float | None = None) -> list[Path]:
    """Zero-length Fast DDS port files in ``shm_dir`` last modified ``min_age_s`` or more
    seconds before ``now_s`` (wall clock, default now), sorted by name."""
    now_s = time.time() if now_s is None else now_s
    try:
        names = os.listdir(shm_dir)
    except OSError:          # no /dev/shm (not Linux): nothing to hang on
        return []
    stale = []
    for name in names:
        if not PORT_FILE.fullmatch(name):
            continue
        path = Path(shm_dir) / name
        try:
            info = path.stat()
        except OSError:      # removed meanwhile
            continue
        if info.st_size == 0 and now_s - info.st_mtime >= min_age_s:
            stale.append(path)
    return sorted(stale)


def remove_stale_port_files(shm_dir: Path = SHM_DIR, min_age_s: float = MIN_AGE_S) -> list[Path]:
    """Remove the files :func:`stale_port_files` finds; return those this call removed
    (another process may remove one first; a file we may not remove is left)."""
    removed = []
    for path in stale_port_files(shm_dir, min_age_s):
        try:
            path.unlink()
        except OSError:
            continue
        removed.append(path)
    return removed


def heal(who: str, shm_dir: Path = SHM_DIR, min_age_s: float = MIN_AGE_S) -> list[Path]:
    """Remove stale port files before ``who`` creates a participant, saying so on stderr.
    A zero-length port file too young to judge is waited for (at most ``min_age_s``) until
    it is sized, gone or old enough to be stale."""
    deadline = time.monotonic() + min_age_s
    while stale_port_files(shm_dir, 0.0) != stale_port_files(shm_dir, min_age_s) \
            and time.monotonic() < deadline:
        time.sleep(0.1)
    removed = remove_stale_port_files(shm_dir, min_age_s)
    for path in removed:
        print(f'[{who}] removed {path}: a zero-length Fast DDS shared-memory port left by a '
              'killed process, on which every new participant would hang (fmfc_ros/runtime/shm_ports.py)',
              file=sys.stderr, flush=True)
    return removed
