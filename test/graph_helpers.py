"""Running the node graph from tests: `fmfc launch` in a subprocess, and a probe node."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from fmfc_ros.runtime import shm_ports


def launch_command(out: Path, *args: str) -> list[str]:
    return [sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--out', str(out), '--json',
            '--quiet', *args]


def run_graph(out: Path, *args: str, timeout: float = 300.0) -> dict:
    """Fly the graph to the end; returns launch's JSON report (raises with the logs)."""
    proc = subprocess.run(launch_command(out, *args), capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f'fmfc launch failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}')
    return json.loads(proc.stdout.strip().splitlines()[-1])


class Probe:
    """An rclpy node inside the test process, on the test's ROS_DOMAIN_ID."""

    def __init__(self, name: str = 'test_probe') -> None:
        shm_ports.heal(name)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, done, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def drain(self, received_lists, quiet_s: float = 1.0, limit_s: float = 30.0) -> None:
        """Spin until none of ``received_lists`` has grown for ``quiet_s``."""
        deadline = time.monotonic() + limit_s
        sizes, since = None, time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - since < quiet_s:
            self.executor.spin_once(timeout_sec=0.05)
            now = [len(r) for r in received_lists]
            if now != sizes:
                sizes, since = now, time.monotonic()

    def subscribe(self, msg_type, topic: str, depth: int = 100_000, latched: bool = False,
                  repeats: bool = False):
        """Record every message; ``latched`` also takes what was sent before matching.
        Exact repeats of a message already received are dropped, as the package's own
        readers drop them (its latched publishers send their last sample again whenever a
        subscriber matches, docs/graph.md "QoS"), unless ``repeats``."""
        received = []
        seen: set[bytes] = set()

        def take(msg) -> None:
            if not repeats:
                key = serialize_message(msg)
                if key in seen:
                    return
                seen.add(key)
            received.append(msg)
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                         else DurabilityPolicy.VOLATILE)
        self.node.create_subscription(msg_type, topic, take, qos)
        return received

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


class ParameterClient:
    """The position controller's parameter services (as `ros2 param` uses them), found
    once when built. Build it right after starting a lockstep graph, before the sim time
    at which a test changes a parameter: the flight runs as fast as DDS allows, and a
    service discovered at that moment instead (seconds on a loaded machine) let a 40 s
    run end before the call reached the node."""

    def __init__(self, probe, node: str = '/hummingbird/position_controller',
                 timeout_s: float = 120.0) -> None:
        self.probe = probe
        self.setter = probe.node.create_client(SetParameters, f'{node}/set_parameters')
        self.getter = probe.node.create_client(GetParameters, f'{node}/get_parameters')
        assert self.setter.wait_for_service(timeout_sec=timeout_s), f'{node}/set_parameters'
        assert self.getter.wait_for_service(timeout_sec=timeout_s), f'{node}/get_parameters'

    def set(self, name, value):
        """Set one parameter; the SetParameters result."""
        if isinstance(value, float):
            typed = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        else:
            typed = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        request = SetParameters.Request(parameters=[Parameter(name=name, value=typed)])
        future = self.setter.call_async(request)
        assert self.probe.spin_until(future.done, 30.0)
        return future.result().results[0]

    def get(self, names):
        future = self.getter.call_async(GetParameters.Request(names=list(names)))
        assert self.probe.spin_until(future.done, 30.0)
        return future.result().values
