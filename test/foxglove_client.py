"""A Foxglove WebSocket client for the tests, written from the protocol's public spec
(foxglove/ws-protocol docs/spec.md, v1): JSON ops ``serverInfo``, ``advertise``,
``status``, ``parameterValues`` from the server; ``subscribe``, ``unsubscribe``,
``advertise`` / ``unadvertise`` (client channels), ``getParameters``, ``setParameters``
from the client; binary frames: server opcode 1 = message data (uint32 subscription id,
uint64 timestamp ns, payload), 2 = time (uint64 ns); client opcode 1 = message data
(uint32 channel id, payload), all little endian.

foxglove-sdk 0.30 negotiates the subprotocol ``foxglove.sdk.v1`` (the v1 messages under
the SDK's name) and refuses a client offering only ``foxglove.websocket.v1``; the client
offers both. Also a minimal protobuf reader, enough to decode the SDK's
``foxglove.SceneUpdate`` with the field numbers taken from the schema the server sends.
"""
from __future__ import annotations

import base64
import contextlib
import json
import re
import socket
import struct
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
#: Seconds after a refusal of the SDK race (docs/foxglove.md) that the subscription is sent
#: again, one entry per try: sent back at once, three tries in a row were refused within
#: the same window in a loaded CI run, so they are spread over about 8 s.
RESUBSCRIBE_AFTER_S = (0.05, 0.2, 0.5, 1.0, 2.0, 4.0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@dataclass
class Received:
    log_time_ns: int
    payload: bytes


@dataclass
class FoxgloveClient:
    url: str
    ws: Any = None
    server_info: dict = field(default_factory=dict)
    channels: dict[int, dict] = field(default_factory=dict)          # by channel id
    messages: dict[int, list[Received]] = field(default_factory=dict)  # by subscription id
    statuses: list[dict] = field(default_factory=list)
    parameter_values: list[dict] = field(default_factory=list)
    time_ns: int | None = None
    #: Subscriptions sent again after the server refused them as "Unknown channel ID" for a
    #: channel it had advertised (the SDK race in docs/foxglove.md), as (channel id, sub id).
    resubscribed: list[tuple[int, int]] = field(default_factory=list)
    _subscriptions: dict[int, int] = field(default_factory=dict)    # channel id -> sub id
    _resubscribe_due: list[tuple[float, int, int]] = field(default_factory=list)  # (t, cid, sub)
    _next_id: int = 1
    _stack: Any = None

    @classmethod
    def connect(cls, url: str, timeout_s: float = 120.0,
                alive: Callable[[], bool] = lambda: True) -> 'FoxgloveClient':
        """Connect, retrying while the server is not up yet."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                stack = contextlib.ExitStack()
                ws = stack.enter_context(connect(url, subprotocols=SUBPROTOCOLS,
                                                 compression=None, max_size=None,
                                                 open_timeout=5))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline or not alive():
                    raise
                time.sleep(0.2)
        client = cls(url, ws, _stack=stack)
        assert client.pump(lambda: client.server_info, 30.0), 'no serverInfo'
        return client

    # -- receiving -------------------------------------------------------------------------
    def pump(self, done: Callable[[], Any], timeout_s: float) -> bool:
        """Handle incoming frames until ``done()`` or the timeout."""
        deadline = time.monotonic() + timeout_s
        while not done():
            now = time.monotonic()
            left = deadline - now
            if left <= 0:
                return False
            try:
                self.send_due_resubscriptions(now)
                frame = self.ws.recv(timeout=min(
                    left, 0.5, *(due - now for due, _, _ in self._resubscribe_due)))
            except TimeoutError:
                continue
            except ConnectionClosed:
                return bool(done())
            self._handle(frame)
        return True

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg['op']
            if op == 'serverInfo':
                self.server_info = msg
            elif op == 'advertise':
                for channel in msg['channels']:
                    self.channels[channel['id']] = channel
            elif op == 'unadvertise':
                for cid in msg['channelIds']:
                    self.channels.pop(cid, None)
            elif op == 'status':
                self.statuses.append(msg)
                self._resubscribe_if_refused_early(msg)
            elif op == 'parameterValues':
                self.parameter_values.append(msg)
            return
        opcode = frame[0]
        if opcode == 1:
            sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
            self.messages.setdefault(sub_id, []).append(Received(log_time, bytes(frame[13:])))
        elif opcode == 2:
            (self.time_ns,) = struct.unpack_from('<Q', frame, 1)

    def _resubscribe_if_refused_early(self, status: dict) -> None:
        """foxglove-sdk 0.30 can advertise a channel made while a client is connected a
        moment before it will accept a subscription to it, and then refuses one that comes
        in between with "Unknown channel ID: N" and forgets it. A subscription refused so
        for a channel this client saw advertised (and not withdrawn) is sent again, at most
        as many times per channel as RESUBSCRIBE_AFTER_S has delays, each that long after
        the refusal (by ``pump``); a channel the server really does not know stays refused."""
        found = re.fullmatch(r'Unknown channel ID: (\d+)', status.get('message', ''))
        if status.get('level') != 2 or found is None:
            return
        channel_id = int(found.group(1))
        sub_id = self._subscriptions.get(channel_id)
        tries = sum(1 for cid, _ in self.resubscribed if cid == channel_id)
        if sub_id is None or channel_id not in self.channels or tries >= len(RESUBSCRIBE_AFTER_S):
            return
        self.resubscribed.append((channel_id, sub_id))
        self._resubscribe_due.append((time.monotonic() + RESUBSCRIBE_AFTER_S[tries], channel_id,
                                      sub_id))

    def send_due_resubscriptions(self, now: float) -> None:
        """Send the subscriptions due again by ``now`` (monotonic s) that still stand."""
        due = [d for d in self._resubscribe_due if d[0] <= now]
        self._resubscribe_due = [d for d in self._resubscribe_due if d[0] > now]
        for _, channel_id, sub_id in due:
            if self._subscriptions.get(channel_id) == sub_id and channel_id in self.channels:
                self.send({'op': 'subscribe',
                           'subscriptions': [{'id': sub_id, 'channelId': channel_id}]})

    # -- requests --------------------------------------------------------------------------
    def _id(self) -> int:
        self._next_id += 1
        return self._next_id

    def send(self, op: dict) -> None:
        self.ws.send(json.dumps(op))

    def channel(self, topic: str) -> dict | None:
        return next((c for c in self.channels.values() if c['topic'] == topic), None)

    def wait_channel(self, topic: str, timeout_s: float = 60.0) -> dict:
        assert self.pump(lambda: self.channel(topic), timeout_s), (
            f'{topic} never advertised; channels: '
            f'{sorted(c["topic"] for c in self.channels.values())}')
        return self.channel(topic)

    def subscribe(self, topic: str, timeout_s: float = 60.0) -> int:
        channel = self.wait_channel(topic, timeout_s)
        sub_id = self._id()
        self._subscriptions[channel['id']] = sub_id
        self.send({'op': 'subscribe',
                   'subscriptions': [{'id': sub_id, 'channelId': channel['id']}]})
        self.messages.setdefault(sub_id, [])
        return sub_id

    def unsubscribe(self, sub_id: int) -> None:
        self._subscriptions = {c: s for c, s in self._subscriptions.items() if s != sub_id}
        self.send({'op': 'unsubscribe', 'subscriptionIds': [sub_id]})

    def advertise(self, topic: str, encoding: str, schema_name: str) -> int:
        cid = self._id()
        self.send({'op': 'advertise', 'channels': [{'id': cid, 'topic': topic, 'encoding': encoding,
                                                   'schemaName': schema_name}]})
        return cid

    def publish(self, channel_id: int, payload: bytes) -> None:
        self.ws.send(b'\x01' + struct.pack('<I', channel_id) + payload)

    def _request(self, op: dict, timeout_s: float) -> dict:
        request_id = f'req-{self._id()}'
        self.send({**op, 'id': request_id})
        found: list[dict] = []

        def answered():
            found[:] = [m for m in self.parameter_values if m.get('id') == request_id]
            return found
        assert self.pump(answered, timeout_s), f'no answer to {op["op"]}'
        return {p['name']: p.get('value') for p in found[0]['parameters']}

    def get_parameters(self, names: list[str], timeout_s: float = 30.0) -> dict[str, Any]:
        return self._request({'op': 'getParameters', 'parameterNames': names}, timeout_s)

    def set_parameters(self, values: dict[str, Any], timeout_s: float = 30.0) -> dict[str, Any]:
        return self._request({'op': 'setParameters', 'parameters': [
            {'name': n, 'value': v} for n, v in values.items()]}, timeout_s)

    def close(self) -> None:
        self._stack.close()


# -- protobuf, enough for foxglove.SceneUpdate ----------------------------------------------
def _varint(data: bytes, pos: int) -> tuple[int, int]:
    result = shift = 0
    while True:
        byte = data[pos]
        pos += 1
        result |= (byte & 0x7F) << shift
        if byte < 0x80:
            return result, pos
        shift += 7


def protobuf_fields(data: bytes) -> dict[int, list]:
    """Field number -> values (ints for varints and fixed, bytes for length-delimited)."""
    out: dict[int, list] = {}
    pos = 0
    while pos < len(data):
        key, pos = _varint(data, pos)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, pos = _varint(data, pos)
        elif wire == 1:
            value, pos = data[pos:pos + 8], pos + 8
        elif wire == 2:
            length, pos = _varint(data, pos)
            value, pos = data[pos:pos + length], pos + length
        elif wire == 5:
            value, pos = data[pos:pos + 4], pos + 4
        else:
            raise ValueError(f'wire type {wire}')
        out.setdefault(number, []).append(value)
    return out


def message_fields(schema_b64: str) -> dict[str, dict[str, tuple[int, str]]]:
    """From a protobuf FileDescriptorSet (base64): message name -> field name ->
    (number, type name or '') (descriptor.proto: FileDescriptorSet.file = 1,
    FileDescriptorProto.package = 2 / message_type = 4, DescriptorProto.name = 1 /
    field = 2, FieldDescriptorProto.name = 1 / number = 3 / type_name = 6)."""
    out: dict[str, dict[str, tuple[int, str]]] = {}
    for file in protobuf_fields(base64.b64decode(schema_b64)).get(1, []):
        f = protobuf_fields(file)
        package = f.get(2, [b''])[0].decode()
        for message in f.get(4, []):
            m = protobuf_fields(message)
            name = f'{package}.{m[1][0].decode()}'
            out[name] = {}
            for fd in m.get(2, []):
                d = protobuf_fields(fd)
                out[name][d[1][0].decode()] = (d[3][0], d.get(6, [b''])[0].decode().lstrip('.'))
    return out


def decode(data: bytes, message: str, schema: dict) -> dict[str, list]:
    """A protobuf message as field name -> values, nested messages decoded."""
    fields = schema[message]
    by_number = {number: (name, type_name) for name, (number, type_name) in fields.items()}
    raw = protobuf_fields(data)
    out: dict[str, list] = {}
    for number, values in raw.items():
        if number not in by_number:
            continue
        name, type_name = by_number[number]
        if type_name in schema:
            out[name] = [decode(v, type_name, schema) for v in values]
        else:
            out[name] = values
    return out


def double(value: bytes) -> float:
    return struct.unpack('<d', value)[0]
