"""How a run was made: package version, source commit, command line, time."""
from __future__ import annotations

import subprocess
import sys
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from fmfc_ros.params.files import config_dir


def package_version() -> str:
    try:
        return version('fmfc_ros')
    except PackageNotFoundError:
        return 'unknown (not installed)'


def git_commit() -> str:
    """The commit of the source checkout in use (or of the working directory), if any."""
    for where in (config_dir().parent, Path.cwd()):
        try:
            out = subprocess.run(['git', '-C', str(where), 'describe', '--always', '--dirty',
                                  '--abbrev=40'], capture_output=True, text=True, timeout=5)
        except (OSError, subprocess.SubprocessError):
            continue
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    return 'unknown'


def provenance() -> dict[str, str]:
    return {'package_version': package_version(), 'git_commit': git_commit(),
            'command': ' '.join(sys.argv), 'python': sys.version.split()[0],
            'created_utc': datetime.now(timezone.utc).isoformat(timespec='seconds')}
