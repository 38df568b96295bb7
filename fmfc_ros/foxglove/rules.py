"""The foxglove_bridge node's rules, without ROS or Foxglove: where it listens, which
topics it serves, which client channels it accepts, how a client's parameter value
becomes a ROS one, when a ROS subscription is made or dropped, and what counts as a
flooding client. The node (``fmfc_ros.nodes.foxglove_bridge``) only wires them up.
"""
from __future__ import annotations

import ipaddress
import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.patterns import TopicFilter
from fmfc_ros.params.spec import Spec, read_params

DEFAULT_PORT_SPEC = Spec('port', 'int', 'TCP port of the Foxglove WebSocket server (0: any free '
                         'port, logged at start)', '', low=0, high=65535)
BRIDGE_SPECS = (
    Spec('host', 'str', 'address the Foxglove WebSocket server binds to (127.0.0.1: this '
         'machine only)'),
    DEFAULT_PORT_SPEC,
    Spec('serve_include', 'str[]', 'regular expressions: full topic names served'),
    Spec('serve_exclude', 'str[]', 'regular expressions: full topic names never served'),
    Spec('scene_topic', 'str', 'channel of the 3D view (foxglove.SceneUpdate, protobuf)'),
    Spec('parameter_nodes', 'str[]', 'nodes (relative to the namespace) whose parameters '
         'clients may get and set'),
    Spec('client_topics', 'str[]', 'keys of topics.* that clients may publish to'),
    Spec('subscription_linger_s', 'float', 'wall time a topic stays subscribed after its last '
         'viewer left (so a client toggling a subscription does not churn DDS)', 's',
         low=0.0, high=3600.0),
    Spec('discovery_period_s', 'float', 'wall time between looks for new topics', 's',
         low=0.0, low_open=True, high=60.0),
    Spec('service_timeout_s', 'float', 'wall time to wait for a node\'s parameter service', 's',
         low=0.0, low_open=True, high=3600.0),
    Spec('client_pose_height_m', 'float', 'height a client\'s pose at z = 0 is flown at '
         '(Foxglove\'s 3D publish tool clicks on the ground plane); 0 keeps z = 0', 'm',
         low=0.0, high=1000.0),
    Spec('flood_requests_per_s', 'float', 'subscribe/unsubscribe requests per second above '
         'which a client counts as flooding', '1/s', low=0.0, low_open=True, high=1e9),
    Spec('client_control', 'str', 'whether clients may steer (publish to client_topics, set '
         'the parameters of parameter_nodes): auto only on a loopback address, allow always '
         '(fmfc launch --foxglove-control), refuse never; reads are always served',
         choices=('auto', 'allow', 'refuse')),
    Spec('fleet.vehicles', 'str[]', 'a fleet: the vehicles drawn, each from its own topics under '
         '/<name>/, with its own nodes\' parameters and client topics (empty: one vehicle, '
         'this node\'s namespace)'),
    Spec('fleet.airframes', 'str[]', 'a fleet: per vehicle, its vehicle_name (what the view '
         'draws; empty: this node\'s vehicle_name for all)'),
)


@dataclass(frozen=True)
class BridgeSettings:
    """The Foxglove bridge's own parameters (``BRIDGE_SPECS``), checked."""

    host: str
    port: int
    serves: TopicFilter
    scene_topic: str
    parameter_nodes: tuple[str, ...]
    client_topics: tuple[str, ...]
    subscription_linger_s: float
    discovery_period_s: float
    service_timeout_s: float
    client_pose_height_m: float
    flood_requests_per_s: float
    #: What clients may change (``control_policy``), and the parameter that said so.
    control: 'ControlPolicy'
    client_control_setting: str
    #: A fleet's vehicles and their airframes (empty: one vehicle, the node's namespace).
    vehicles: tuple[str, ...] = ()
    airframes: tuple[str, ...] = ()

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'BridgeSettings':
        v = read_params(BRIDGE_SPECS, params, where, allow_unknown=True)
        return cls(v['host'], v['port'], served_topics(v['serve_include'], v['serve_exclude']),
                   v['scene_topic'], tuple(v['parameter_nodes']), tuple(v['client_topics']),
                   v['subscription_linger_s'], v['discovery_period_s'], v['service_timeout_s'],
                   v['client_pose_height_m'], v['flood_requests_per_s'],
                   control_policy(v['host'], v['client_control']), v['client_control'],
                   tuple(v['fleet.vehicles']), _airframes(v, where))


def _airframes(v: Mapping[str, Any], where: str) -> tuple[str, ...]:
    names, airframes = tuple(v['fleet.vehicles']), tuple(v['fleet.airframes'])
    if airframes and len(airframes) != len(names):
        raise ParameterError(f"{where}: parameter 'fleet.airframes' has {len(airframes)} entries; "
                             f"'fleet.vehicles' has {len(names)}: one per vehicle (or none)")
    return airframes


# -- who may steer ---------------------------------------------------------------------------
#: How a user lets clients steer a bridge that is not on loopback.
CONTROL_OPTION = 'fmfc launch --foxglove-control (parameter client_control: allow)'


def is_loopback(host: str) -> bool:
    """Whether a server bound to ``host`` is reachable from this machine only: 127.0.0.0/8,
    ::1 and the name ``localhost``. Every other address (0.0.0.0 and :: included, which bind
    every interface) and every other name is not."""
    if host.strip().lower() == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host.strip().strip('[]')).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class ControlPolicy:
    """Whether clients may publish and set parameters, and why."""

    allowed: bool
    host: str
    setting: str          # client_control

    def refusal(self, what: str) -> str:
        """The error status for a client's attempt at ``what`` on a read-only bridge."""
        why = ('client_control is refuse' if self.setting == 'refuse' else
               f'it serves {self.host}, not a loopback address')
        return (f'{what} refused: this Foxglove bridge is read-only ({why}); '
                f'{CONTROL_OPTION} lets clients steer')

    @property
    def exposed(self) -> bool:
        """Steering allowed on an address other machines can reach (warned at start)."""
        return self.allowed and not is_loopback(self.host)


def control_policy(host: str, setting: str) -> ControlPolicy:
    """``client_control`` on a server bound to ``host``: ``auto`` allows steering on loopback
    only, ``allow`` always, ``refuse`` never."""
    allowed = setting == 'allow' or (setting == 'auto' and is_loopback(host))
    return ControlPolicy(allowed, host, setting)


class AddressError(ValueError):
    """A listen address that cannot be used."""


def parse_address(text: str, default_host: str, default_port: int) -> tuple[str, int]:
    """``PORT``, ``HOST:PORT``, ``HOST`` or ``[IPv6]:PORT`` -> (host, port)."""
    text = text.strip()
    if not text:
        return default_host, default_port
    host, port_text = default_host, ''
    if text.startswith('['):
        end = text.find(']')
        if end < 0:
            raise AddressError(f'{text!r}: unclosed "[" in an IPv6 address')
        host, rest = text[1:end], text[end + 1:]
        if rest and not rest.startswith(':'):
            raise AddressError(f'{text!r}: expected [HOST]:PORT')
        port_text = rest[1:]
    elif text.isdigit():
        port_text = text
    elif text.count(':') == 1:
        host, port_text = text.split(':')
    elif ':' in text:
        host = text   # a bare IPv6 address
    else:
        host = text
    if not host:
        raise AddressError(f'{text!r}: empty host')
    if port_text == '':
        return host, default_port
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise AddressError(f'{text!r}: the port must be a number in 0..65535')
    return host, int(port_text)


def websocket_url(host: str, port: int) -> str:
    shown = f'[{host}]' if ':' in host else host
    return f'ws://{shown}:{port}'


def served_topics(include: Iterable[str], exclude: Iterable[str]) -> TopicFilter:
    """``serve_include`` / ``serve_exclude`` on full topic names."""
    return TopicFilter(include, exclude, 'serve_include', 'serve_exclude')


# -- client publishing ---------------------------------------------------------------------
#: Message encodings a client may publish in: ROS 2 CDR bytes, or JSON of the message's
#: fields (what Foxglove's panels write for servers that offer it).
CLIENT_ENCODINGS = ('cdr', 'json')


def ros2_type_names(type_name: str) -> set[str]:
    """``pkg/msg/Type`` and its ROS 1 style spelling ``pkg/Type``."""
    package, _, name = type_name.partition('/msg/')
    return {type_name, f'{package}/{name}'}


def client_channel_refusal(topic: str, encoding: str, schema_name: str,
                           allowed: Mapping[str, str]) -> str | None:
    """Why a client channel is refused, or None. ``allowed``: full topic -> ROS type."""
    if topic not in allowed:
        return (f'client channel on {topic!r} refused: clients may publish only to '
                f'{", ".join(sorted(allowed))}')
    if encoding not in CLIENT_ENCODINGS:
        return (f'client channel on {topic!r} refused: encoding {encoding!r}; accepted: '
                f'{", ".join(CLIENT_ENCODINGS)}')
    if schema_name and schema_name not in ros2_type_names(allowed[topic]):
        return (f'client channel on {topic!r} refused: schema {schema_name!r}; the topic '
                f'carries {allowed[topic]}')
    return None


def client_stamp_ns(stamp_ns: int, now_ns: int, max_lead_ns: int) -> int:
    """The stamp a client's set point is republished with: its own when it is a sim time
    not more than ``max_lead_ns`` ahead of the clock, else 0 (in force at once). A viewer
    may stamp with its wall clock, which the sim-time graph would never reach."""
    if 0 <= stamp_ns <= now_ns + max_lead_ns:
        return stamp_ns
    return 0


def client_pose_z_m(z_m: float, height_m: float) -> float:
    """The height a client's set point is flown at: its own, or ``height_m`` for a pose on
    the ground plane (z = 0 exactly, as Foxglove's 3D panel publishes a clicked point)."""
    return height_m if z_m == 0.0 else z_m


# -- parameters ---------------------------------------------------------------------------
#: ROS parameter kinds (rcl_interfaces/ParameterType names, lower case).
PARAMETER_KINDS = ('bool', 'integer', 'double', 'string', 'byte_array', 'bool_array',
                   'integer_array', 'double_array', 'string_array')


class ParameterValueError(ValueError):
    """A client's value that the parameter's type cannot take."""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def coerce_parameter(kind: str, value: Any, name: str) -> Any:
    """A client's value (JSON types: number, bool, string, list) as a value of ROS kind
    ``kind``: integers become floats for doubles, whole floats integers for integers."""
    def fail(expected: str) -> ParameterValueError:
        return ParameterValueError(f'parameter {name!r}: {value!r} is not {expected}')

    if kind == 'bool':
        if isinstance(value, bool):
            return value
        raise fail('a boolean')
    if kind == 'integer':
        if _is_number(value) and float(value).is_integer():
            return int(value)
        raise fail('an integer')
    if kind == 'double':
        if _is_number(value) and math.isfinite(float(value)):
            return float(value)
        raise fail('a finite number')
    if kind == 'string':
        if isinstance(value, str):
            return value
        raise fail('a string')
    if kind == 'byte_array':
        if isinstance(value, (bytes, bytearray)):
            return bytes(value)
        raise fail('bytes')
    if kind.endswith('_array'):
        if not isinstance(value, (list, tuple)):
            raise fail(f'a list ({kind})')
        element = kind[:-len('_array')]
        return [coerce_parameter(element, v, f'{name}[{i}]') for i, v in enumerate(value)]
    raise ParameterValueError(f'parameter {name!r}: unsupported type {kind!r}')


def foxglove_parameter_name(node_fqn: str, name: str) -> str:
    """``/ns/node.param``: the name a client sees (as ROS 2's foxglove_bridge names them)."""
    return f'{node_fqn}.{name}'


def split_parameter_name(full: str, node_fqns: Iterable[str]) -> tuple[str, str] | None:
    """(node, param) of a client's parameter name, or None if it names no served node."""
    for fqn in sorted(node_fqns, key=len, reverse=True):
        if full.startswith(fqn + '.') and len(full) > len(fqn) + 1:
            return fqn, full[len(fqn) + 1:]
    return None


# -- subscriptions and clients --------------------------------------------------------------
@dataclass
class SubscriptionPlan:
    """Which topics should have a ROS subscription: those a viewer wants, and those one
    wanted less than ``linger_s`` ago."""

    linger_s: float

    def __post_init__(self) -> None:
        self._last_wanted: dict[str, float] = {}

    def update(self, wanted: Iterable[str], active: Iterable[str],
               now_s: float) -> tuple[set[str], set[str]]:
        """(topics to subscribe, topics to drop) given the topics wanted now and those
        subscribed."""
        wanted, active = set(wanted), set(active)
        for topic in wanted:
            self._last_wanted[topic] = now_s
        keep = {t for t, at in self._last_wanted.items() if now_s - at <= self.linger_s}
        for topic in set(self._last_wanted) - keep - wanted:
            del self._last_wanted[topic]
        return (wanted | keep) - active, active - wanted - keep


class FloodGuard:
    """Counts each client's subscribe/unsubscribe requests over a sliding second; a client
    above ``limit_per_s`` is flooding (reported once per episode)."""

    def __init__(self, limit_per_s: float, window_s: float = 1.0) -> None:
        self.limit = limit_per_s
        self.window_s = window_s
        self._events: dict[int, deque[float]] = {}
        self._flooding: set[int] = set()

    def note(self, client_id: int, now_s: float) -> bool:
        """Record one request; True when this request starts a flood."""
        events = self._events.setdefault(client_id, deque())
        events.append(now_s)
        while events and now_s - events[0] > self.window_s:
            events.popleft()
        rate = len(events) / self.window_s
        if rate > self.limit:
            if client_id not in self._flooding:
                self._flooding.add(client_id)
                return True
            return False
        if rate <= self.limit / 2:
            self._flooding.discard(client_id)
        return False

    def flooding(self, client_id: int) -> bool:
        return client_id in self._flooding
