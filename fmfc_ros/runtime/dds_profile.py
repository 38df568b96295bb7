"""The package's Fast DDS profile (``config/fastdds.xml``) for every participant it makes.

The profile shortens the participant lease (a SIGKILLed process leaves the graph in 2 s,
not 20) and the reliable writers' heartbeat (0.1 s, not 3 s: a writer that waits at its end
until its readers have acknowledged, as the simulator and ``fmfc bag play`` do, waited up
to 3 s for the next heartbeat), and makes the participant listen over UDP only (a
SIGKILLed node's shared-memory port could stall its live peers past their lease: the
profile's comment). ``fmfc launch`` gives it to the nodes it starts; a node or
``fmfc bag play`` started on its own takes it too, just before ``rclpy.init``. A profile
file the user named (either variable Fast DDS reads) is kept.
"""
from __future__ import annotations

from typing import MutableMapping

#: The environment variables Fast DDS reads for its XML profile file.
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def with_package_profile(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """``env`` naming the package's profile file unless it already names one."""
    if not any(env.get(name) for name in PROFILE_VARIABLES):
        from fmfc_ros.params.files import config_dir
        env[PROFILE_VARIABLES[0]] = str(config_dir() / 'fastdds.xml')
    return env
