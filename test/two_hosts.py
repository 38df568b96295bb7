"""Two stand-in hosts on this machine, for the test and the benchmark of a graph across
hosts (docs/distributed.md): two network namespaces joined by a veth pair whose ends both
live inside them, so no packet of theirs touches this machine's interfaces.

``TwoHosts`` makes them (root and ``ip netns`` are needed; ``cannot_run()`` says why they
cannot be made here), gives the command each host runs (``ip netns exec``) and its
environment (the discovery a user on two machines sets: ``ROS_STATIC_PEERS`` naming both
hosts), cuts and restores the link, and deletes both namespaces however it is left.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from fmfc_ros.runtime.dds_profile import with_package_profile

#: Each host's address on the link (a /30 of its own: the namespaces carry nothing else).
ADDRESSES = {'a': '10.213.8.1', 'b': '10.213.8.2'}
PREFIX_LENGTH = 30
#: The simulator's host and the controllers' host (docs/distributed.md).
SIM_HOST_NODES = ('sim_node', 'metrics_recorder')
CONTROL_HOST_NODES = ('trajectory_generator', 'position_controller', 'attitude_controller')
REPO = Path(__file__).resolve().parents[1]


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)


def cannot_run() -> str | None:
    """Why two network namespaces cannot be made here, or None (tried, not guessed)."""
    if os.geteuid() != 0:
        return 'two network namespaces need root (ip netns add)'
    if shutil.which('ip') is None:
        return 'no ip command (iproute2) to make network namespaces with'
    name = f'fmfc_probe_{os.getpid()}'
    try:
        added = _ip('netns', 'add', name)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f'ip netns add failed: {exc}'
    if added.returncode != 0:
        return f'ip netns add failed: {added.stderr.strip() or added.returncode}'
    _ip('netns', 'delete', name)
    return None


class TwoHosts:
    """Host ``a`` and host ``b`` (see the module docstring); a context manager."""

    def __init__(self, tag: str) -> None:
        self.namespaces = {host: f'fmfc_{tag}_{host}' for host in ADDRESSES}
        self.devices = {host: f'veth_{host}' for host in ADDRESSES}

    def __enter__(self) -> 'TwoHosts':
        try:
            self._make()
        except BaseException:
            self.delete()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.delete()

    def _run(self, *args: str) -> None:
        done = _ip(*args)
        if done.returncode != 0:
            raise RuntimeError(f'ip {" ".join(args)}: {done.stderr.strip()}')

    def _make(self) -> None:
        a, b = self.namespaces['a'], self.namespaces['b']
        # Named after the caller's reserved domain: one of the same name is a leftover of a
        # run killed before it could delete it.
        self.delete()
        self._run('netns', 'add', a)
        self._run('netns', 'add', b)
        # Made inside host a with its peer end moved straight into host b: neither end is
        # ever an interface of this machine's own namespace.
        self._run('-n', a, 'link', 'add', self.devices['a'], 'type', 'veth', 'peer', 'name',
                  self.devices['b'], 'netns', b)
        for host, namespace in self.namespaces.items():
            self._run('-n', namespace, 'addr', 'add', f'{ADDRESSES[host]}/{PREFIX_LENGTH}',
                      'dev', self.devices[host])
            self._run('-n', namespace, 'link', 'set', 'lo', 'up')
            self._run('-n', namespace, 'link', 'set', self.devices[host], 'up')

    def delete(self) -> None:
        """Both namespaces gone (the veth pair with them); what is not there is skipped."""
        for namespace in self.namespaces.values():
            _ip('netns', 'delete', namespace)

    def environment(self, domain_id: int) -> dict[str, str]:
        """What each host's processes run with: the domain, discovery by static peers
        naming both hosts (and the subnet range, which static peers need), the package's
        Fast DDS profile (UDP only: no shared memory between the two)."""
        env = with_package_profile(dict(os.environ))
        env.update({'ROS_DOMAIN_ID': str(domain_id), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
                    'ROS_STATIC_PEERS': ';'.join(ADDRESSES.values()),
                    'AMENT_PREFIX_PATH': env.get('AMENT_PREFIX_PATH', sys.prefix)})
        return env

    def command(self, host: str, *argv: str) -> list[str]:
        return ['ip', 'netns', 'exec', self.namespaces[host], *argv]

    def launch(self, host: str, out: Path, *args: str) -> list[str]:
        """``fmfc launch`` of host ``a``'s (simulator, recorder) or ``b``'s (controllers)
        share of the graph, from this tree."""
        nodes = SIM_HOST_NODES if host == 'a' else CONTROL_HOST_NODES
        return self.command(host, sys.executable, '-m', 'fmfc_ros.cli', 'launch',
                            '--nodes', ','.join(nodes), '--out', str(out), '--quiet', *args)

    def set_link(self, up: bool) -> float:
        """Host a's end of the link up or down (``ip link set ... down``); the monotonic
        time it was done."""
        self._run('-n', self.namespaces['a'], 'link', 'set', self.devices['a'],
                  'up' if up else 'down')
        return time.monotonic()


def stop(process: subprocess.Popen, timeout_s: float = 60.0) -> int:
    """SIGINT (as Ctrl-C) and the exit code; SIGKILL if it outlives ``timeout_s``."""
    if process.poll() is None:
        process.send_signal(2)
        try:
            process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


#: Wall time host a's simulator may take to say its first line (its participant is up).
SIMULATOR_UP_TIMEOUT_S = 120.0


def wait_for_simulator(out: Path, process, timeout_s: float = SIMULATOR_UP_TIMEOUT_S) -> None:
    """Until host a's simulator has printed its first line (``<out>/launch.log``): its
    participant and the recorder's are up, so host b's start after them, the order
    docs/distributed.md gives (a process on host b whose participant came up before any of
    host a's never exchanged a sample with it; starting host a's command first was not
    enough: a suite run had host b's controllers up 1.2 s before host a's simulator, and
    two of the three were never discovered). RuntimeError if it exits or times out."""
    log = Path(out) / 'launch.log'
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if log.is_file() and any(line.startswith('[sim_node] ')
                                 for line in log.read_text(errors='replace').splitlines()):
            return
        if process.poll() is not None:
            raise RuntimeError(f'host a exited ({process.returncode}) before its simulator started')
        time.sleep(0.05)
    raise RuntimeError(f'host a\'s simulator printed nothing within {timeout_s:g} s')
