"""The live 3D view of a flight, as entity descriptions: data in, entities out, no ROS and
no Foxglove here (the foxglove_bridge node turns them into ``foxglove.SceneUpdate``).

Everything is in the ``world`` frame (z up, m), so a viewer needs no tf:

- ``vehicle``: the ground-truth pose: a body box, one arm out to each rotor axis (the
  vehicle's rotor configuration, ``vehicle.rotors.*``) with a rotor disc at each, and an
  arrow along the body x axis (the heading);
- ``reference``: a sphere at the reference in force, and ``path_ahead``: a line through
  the reference for the next ``scene.path_ahead_s`` (from the trajectory the generator
  flies, or, without one, from the queued points a user sent);
- ``flown_path/<k>``: the ground-truth path so far, a point every ``scene.path_spacing_m``
  of travel, in chunks of ``scene.path_chunk_points``: a full chunk never changes again,
  so an update carries only the open chunk (``update``); a viewer that joins late gets
  them all (``all_entities``); past ``scene.path_max_points`` the oldest chunks go;
- ``wind``: an arrow from the vehicle along the air velocity, ``scene.wind_arrow_s`` m
  long per m/s (absent in still air).

Quaternions are (w, x, y, z) as in ``fmfc_ros.model.samples``; colours (r, g, b, a) in 0..1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence, Union

from fmfc_ros.model.reference_queue import ReferenceQueue
from fmfc_ros.model.rotation import quaternion_multiply
from fmfc_ros.model.samples import NS_PER_S, ReferenceSample
from fmfc_ros.model.vehicle import VehicleParams
from fmfc_ros.params.spec import Spec, read_params

WORLD_FRAME = 'world'
Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Rgba = tuple[float, float, float, float]
IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)

SCENE_SPECS = (
    Spec('period_s', 'float', 'sim time between scene updates', 's', low=0.0, low_open=True,
         high=10.0),
    Spec('path_spacing_m', 'float', 'travel between two points of the flown path', 'm',
         low=0.0, low_open=True, high=10.0),
    Spec('path_chunk_points', 'int', 'points per entity of the flown path', '', low=2,
         high=100_000),
    Spec('path_max_points', 'int', 'points of the flown path kept (the oldest chunks go)', '',
         low=2, high=10_000_000),
    Spec('path_ahead_s', 'float', 'how far ahead the reference path reaches', 's', low=0.0,
         high=3600.0),
    Spec('path_ahead_points', 'int', 'points of the reference path ahead', '', low=2,
         high=100_000),
    Spec('wind_arrow_s', 'float', 'length of the wind arrow per m/s of air speed', 's',
         low=0.0, low_open=True, high=100.0),
    Spec('rotor_diameter_m', 'float', 'diameter of the rotor discs drawn', 'm', low=0.0,
         low_open=True, high=10.0),
)


@dataclass(frozen=True)
class SceneSettings:
    period_s: float
    path_spacing_m: float
    path_chunk_points: int
    path_max_points: int
    path_ahead_s: float
    path_ahead_points: int
    wind_arrow_s: float
    rotor_diameter_m: float
    #: Rotor hub positions (x, y) in the body frame, m: where the arms end.
    rotor_hubs_m: tuple[tuple[float, float], ...]

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'SceneSettings':
        """From ``scene.*`` and the vehicle's rotor configuration (checked by their specs)."""
        values = read_params(SCENE_SPECS, params, where, prefix='scene.', allow_unknown=True)
        hubs = VehicleParams.from_params(params, where).rotor_positions_m()
        return cls(rotor_hubs_m=tuple((float(x), float(y)) for x, y, _ in hubs), **values)

    @property
    def arm_length_m(self) -> float:
        """The longest arm (m): the scale of the body box and the heading arrow."""
        return max(math.hypot(x, y) for x, y in self.rotor_hubs_m)


# -- entity descriptions -------------------------------------------------------------------
@dataclass(frozen=True)
class Cube:
    position_m: Vec3
    orientation_wxyz: Quat
    size_m: Vec3
    color: Rgba


@dataclass(frozen=True)
class Sphere:
    position_m: Vec3
    diameter_m: float
    color: Rgba


@dataclass(frozen=True)
class Cylinder:
    """Axis along the local z axis of ``orientation_wxyz``."""

    position_m: Vec3
    orientation_wxyz: Quat
    diameter_m: float
    height_m: float
    color: Rgba


@dataclass(frozen=True)
class Arrow:
    """Pointing along the local x axis of ``orientation_wxyz`` from ``position_m``."""

    position_m: Vec3
    orientation_wxyz: Quat
    shaft_length_m: float
    shaft_diameter_m: float
    head_length_m: float
    head_diameter_m: float
    color: Rgba


@dataclass(frozen=True)
class Line:
    """A line strip through ``points_m``."""

    points_m: tuple[Vec3, ...]
    thickness_m: float
    color: Rgba


Primitive = Union[Cube, Sphere, Cylinder, Arrow, Line]


@dataclass(frozen=True)
class Entity:
    id: str
    stamp_ns: int
    primitives: tuple[Primitive, ...]
    frame_id: str = WORLD_FRAME


@dataclass(frozen=True)
class SceneUpdate:
    """Entities to add or replace, and ids of entities to remove."""

    entities: tuple[Entity, ...]
    deletions: tuple[str, ...] = ()


VEHICLE_COLOR: Rgba = (0.15, 0.15, 0.2, 1.0)
ROTOR_COLOR: Rgba = (0.2, 0.5, 1.0, 0.6)
HEADING_COLOR: Rgba = (1.0, 0.3, 0.1, 1.0)
REFERENCE_COLOR: Rgba = (0.1, 0.8, 0.2, 1.0)
FLOWN_COLOR: Rgba = (0.1, 0.4, 1.0, 1.0)
WIND_COLOR: Rgba = (0.9, 0.8, 0.1, 1.0)


# -- quaternion helpers (w, x, y, z) -------------------------------------------------------
def quat_multiply(a: Quat, b: Quat) -> Quat:
    """The Hamilton product ``a * b`` (``fmfc_ros.model.rotation``'s, on tuples)."""
    return quaternion_multiply(*a, *b)


def rotate(q: Quat, v: Vec3) -> Vec3:
    """``v`` rotated by the unit quaternion ``q``."""
    w, x, y, z = quat_multiply(quat_multiply(q, (0.0, *v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def quat_from_x_axis(direction: Vec3) -> Quat:
    """The rotation taking the x axis to the unit vector along ``direction`` (non-zero)."""
    n = math.sqrt(sum(c * c for c in direction))
    dx, dy, dz = (c / n for c in direction)
    # half-way vector between x and d: q = (1 + dx, 0, -dz, dy) normalised
    w, x, y, z = 1.0 + dx, 0.0, -dz, dy
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if norm < 1e-9:                      # d = -x: half a turn about z
        return (0.0, 0.0, 0.0, 1.0)
    return (w / norm, x / norm, y / norm, z / norm)


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


# -- the scene ----------------------------------------------------------------------------
class FlightScene:
    """The state the view is drawn from, fed with the graph's samples."""

    def __init__(self, settings: SceneSettings, name: str = '') -> None:
        """``name``: a fleet's vehicle; its entities' ids start with ``<name>/``."""
        self.settings = settings
        self.name = name
        self.period_ns = max(1, int(round(settings.period_s * NS_PER_S)))
        self.queue = ReferenceQueue()
        self._trajectory: Callable[[int], ReferenceSample] | None = None
        self._pose: tuple[int, Vec3, Quat] | None = None
        self._wind_m_s: Vec3 = (0.0, 0.0, 0.0)
        self._chunks: list[list[Vec3]] = [[]]
        self._first_chunk = 0              # index of self._chunks[0] in the entity ids
        self._points = 0
        self._dropped: list[str] = []
        self._closed: list[int] = []       # absolute indices of chunks closed since an update
        self._next_update_ns: int | None = None

    # -- inputs ---------------------------------------------------------------------------
    def truth(self, stamp_ns: int, position_m: Vec3, orientation_wxyz: Quat) -> None:
        """The vehicle's true pose at ``stamp_ns``; non-finite samples are ignored."""
        if not (_finite(position_m) and _finite(orientation_wxyz)):
            return
        norm = math.sqrt(sum(c * c for c in orientation_wxyz))
        if norm < 1e-9:
            return
        q = tuple(c / norm for c in orientation_wxyz)
        self._pose = (stamp_ns, tuple(position_m), q)
        self._extend_path(tuple(position_m))

    def wind(self, air_velocity_m_s: Vec3) -> None:
        if _finite(air_velocity_m_s):
            self._wind_m_s = tuple(air_velocity_m_s)

    def references(self, samples: Sequence[ReferenceSample]) -> None:
        """Points of a trajectory or set-point message (queued as the controller does)."""
        samples = [s for s in samples if _finite(s.position_m)]
        if samples:
            self.queue.push(samples)

    def follow(self, trajectory: Callable[[int], ReferenceSample] | None) -> None:
        """The trajectory the generator flies (``sample(stamp_ns)``), for the path ahead;
        None: draw the queued points instead."""
        self._trajectory = trajectory

    # -- outputs --------------------------------------------------------------------------
    def due(self, now_ns: int) -> bool:
        """True once per ``scene.period_s`` of sim time (and at the first call)."""
        if self._next_update_ns is not None and now_ns < self._next_update_ns:
            return False
        self._next_update_ns = (now_ns // self.period_ns + 1) * self.period_ns
        return True

    def update(self, now_ns: int) -> SceneUpdate:
        """What changed: the vehicle, reference, path ahead, wind and the open path chunk,
        and the chunks dropped since the last update."""
        entities = self._live(now_ns)
        for absolute in self._closed:      # their last points came after the last update
            index = absolute - self._first_chunk
            if 0 <= index < len(self._chunks) - 1:
                entities.append(self._chunk_entity(index, now_ns))
        if self._chunks[-1]:
            entities.append(self._chunk_entity(len(self._chunks) - 1, now_ns))
        self._closed = []
        deletions, self._dropped = tuple(self._dropped), []
        return SceneUpdate(tuple(entities), deletions)

    def all_entities(self, now_ns: int) -> SceneUpdate:
        """Every entity (for a viewer that has just subscribed)."""
        entities = self._live(now_ns)
        entities += [self._chunk_entity(i, now_ns) for i, chunk in enumerate(self._chunks)
                     if chunk]
        self._dropped, self._closed = [], []
        return SceneUpdate(tuple(entities))

    def flown_path_m(self) -> list[Vec3]:
        return [p for chunk in self._chunks for p in chunk]

    # -- internals ------------------------------------------------------------------------
    def _extend_path(self, position: Vec3) -> None:
        chunk = self._chunks[-1]
        last = chunk[-1] if chunk else (self._chunks[-2][-1] if len(self._chunks) > 1 else None)
        if last is not None and math.dist(last, position) < self.settings.path_spacing_m:
            return
        if len(chunk) >= self.settings.path_chunk_points:
            # A full chunk stays as it is; the next starts where it ended (no gap).
            self._closed.append(self._first_chunk + len(self._chunks) - 1)
            chunk = [chunk[-1]]
            self._chunks.append(chunk)
            self._points += 1
        chunk.append(position)
        self._points += 1
        while self._points > self.settings.path_max_points and len(self._chunks) > 1:
            self._points -= len(self._chunks.pop(0))
            self._dropped.append(self._chunk_id(self._first_chunk))
            self._first_chunk += 1

    def _chunk_id(self, absolute: int) -> str:
        return self.entity_id(f'flown_path/{absolute}')

    def entity_id(self, base: str) -> str:
        """An entity's id: ``base``, under the vehicle's name in a fleet."""
        return f'{self.name}/{base}' if self.name else base

    def _chunk_entity(self, index: int, now_ns: int) -> Entity:
        points = self._chunks[index]
        if len(points) == 1:
            points = points * 2
        return Entity(self._chunk_id(self._first_chunk + index), now_ns,
                      (Line(tuple(points), 0.02, FLOWN_COLOR),))

    def _live(self, now_ns: int) -> list[Entity]:
        out = []
        if self._pose is not None:
            out.append(self._vehicle(now_ns))
            wind = self._wind_entity(now_ns)
            if wind is not None:
                out.append(wind)
        reference = self.queue.at(now_ns)
        if reference is not None:
            out.append(Entity(self.entity_id('reference'), now_ns,
                              (Sphere(reference.position_m, 0.06, REFERENCE_COLOR),)))
        ahead = self._ahead(now_ns, reference)
        if len(ahead) >= 2:
            out.append(Entity(self.entity_id('path_ahead'), now_ns, (Line(tuple(ahead), 0.015,
                                                          REFERENCE_COLOR),)))
        return out

    def _ahead(self, now_ns: int, reference: ReferenceSample | None) -> list[Vec3]:
        s = self.settings
        if self._trajectory is not None:
            step = s.path_ahead_s * NS_PER_S / (s.path_ahead_points - 1)
            return [tuple(self._trajectory(now_ns + int(round(i * step))).position_m)
                    for i in range(s.path_ahead_points)]
        horizon = now_ns + int(round(s.path_ahead_s * NS_PER_S))
        points = [reference.position_m] if reference is not None else []
        points += [p.position_m for p in self.queue.ahead(now_ns) if p.stamp_ns <= horizon]
        return [tuple(p) for p in points[:s.path_ahead_points]]

    def _vehicle(self, now_ns: int) -> Entity:
        _, position, q = self._pose
        s = self.settings
        arm = s.arm_length_m
        parts: list[Primitive] = [Cube(position, q, (0.6 * arm, 0.6 * arm, 0.06), VEHICLE_COLOR)]
        for x, y in s.rotor_hubs_m:
            axis = (x, y, 0.0)
            mid = _add(position, rotate(q, tuple(0.5 * c for c in axis)))
            arm_q = quat_multiply(q, quat_from_x_axis(axis))
            parts.append(Cube(mid, arm_q, (math.hypot(x, y), 0.02, 0.02), VEHICLE_COLOR))
            parts.append(Cylinder(_add(position, rotate(q, _add(axis, (0.0, 0.0, 0.03)))), q,
                                  s.rotor_diameter_m, 0.005, ROTOR_COLOR))
        parts.append(Arrow(position, q, 1.2 * arm, 0.015, 0.06, 0.04, HEADING_COLOR))
        return Entity(self.entity_id('vehicle'), now_ns, tuple(parts))

    def _wind_entity(self, now_ns: int) -> Entity | None:
        speed = math.sqrt(sum(c * c for c in self._wind_m_s))
        if speed < 1e-6:
            return None
        length = speed * self.settings.wind_arrow_s
        head = min(0.1, 0.3 * length)
        _, position, _ = self._pose
        return Entity(self.entity_id('wind'), now_ns, (Arrow(position, quat_from_x_axis(self._wind_m_s),
                                             length - head, 0.02, head, 0.06, WIND_COLOR),))
