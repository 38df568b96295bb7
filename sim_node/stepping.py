"""How the simulator advances time: its mode, its duration, its statistics file, and the
lockstep protocol's settings (read by the simulator node and its lockstep coordinator,
``fmfc_ros.runtime.lockstep``). No ROS here.

- ``lockstep``: each control period waits for the motor command of the instant it
  published, so a run is deterministic (the engine's numbers bit for bit).
- ``realtime``: paced by the wall clock (``sim_node.pacing``), commands take effect when
  they arrive.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from fmfc_ros.model.samples import NS_PER_S
from fmfc_ros.params.spec import Spec, read_params

MODES = ('lockstep', 'realtime')

RUN_SPECS = (
    Spec('mode', 'str', 'how time advances', choices=MODES),
    Spec('real_time_factor', 'float', 'realtime mode: sim seconds per wall second', '',
         low=0.0, low_open=True, high=1000.0),
    Spec('duration_s', 'float', 'sim time after which the run ends; 0 runs until stopped', 's',
         low=0.0, high=1.0e7),
    Spec('stats_path', 'str', 'JSON file for the run\'s timing statistics (\'\' for none)'),
)

FLEET_SPECS = (
    Spec('fleet.vehicles', 'str[]', 'a fleet in one world: the vehicles\' namespaces (empty: '
         'one vehicle under this node\'s namespace)'),
    Spec('fleet.vehicle_files', 'str[]', 'per vehicle of fleet.vehicles: a parameter file of '
         'sim_node\'s form with what differs from this node\'s values (\'\' for none)'),
)

@dataclass(frozen=True)
class FleetSettings:
    """The simulator's vehicles (``FLEET_SPECS``): empty for its one vehicle."""

    vehicles: tuple[str, ...]
    vehicle_files: tuple[str, ...]

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'FleetSettings':
        from fmfc_ros.params.files import ParameterError
        v = read_params(FLEET_SPECS, params, where, allow_unknown=True)
        names, files = tuple(v['fleet.vehicles']), tuple(v['fleet.vehicle_files'])
        if files and len(files) != len(names):
            raise ParameterError(f"{where}: parameter 'fleet.vehicle_files' has {len(files)} "
                                 f"entries; 'fleet.vehicles' has {len(names)}: one file (or '') "
                                 'per vehicle')
        if len(set(names)) != len(names):
            raise ParameterError(f"{where}: parameter 'fleet.vehicles' = {list(names)}: names repeat")
        return cls(names, files or ('',) * len(names))


LOCKSTEP_SPECS = (
    Spec('lockstep.participants', 'str[]', 'nodes that must be ready before t = 0 (both modes)'),
    Spec('lockstep.start_timeout_s', 'float', 'wall time to wait for the participants', 's',
         low=0.0, low_open=True, high=3600.0),
    Spec('lockstep.command_timeout_s', 'float', 'wall time to wait for a step\'s motor command',
         's', low=0.0, low_open=True, high=3600.0),
    Spec('lockstep.resend_after_s', 'float', 'wall time after which a step\'s odometry is sent '
         'again while its motor command is missing (a best-effort link may have lost it)', 's',
         low=0.0, low_open=True, high=3600.0),
    Spec('lockstep.liveness_check_s', 'float', 'while a command is late, how often to check '
         'that the participants are still in the graph', 's', low=0.0, low_open=True, high=3600.0),
    Spec('lockstep.absent_for_s', 'float', 'a participant missing from every liveness check '
         'for this long is gone and the run stops (a live one that missed its DDS lease on a '
         'loaded machine is back at its next announcement)', 's', low=0.0, low_open=True,
         high=3600.0),
    Spec('lockstep.on_timeout', 'str', 'what a missing motor command does',
         choices=('error', 'hold')),
    Spec('lockstep.recorder', 'str', 'recorder node to keep within the window (\'\' for none)'),
    Spec('lockstep.recorder_window_s', 'float', 'largest lag of the recorder behind the sim',
         's', low=0.0, low_open=True, high=3600.0),
)


@dataclass(frozen=True)
class RunSettings:
    """``mode``, ``real_time_factor``, ``duration_s`` and ``stats_path``."""

    mode: str
    real_time_factor: float
    duration_s: float
    stats_path: str

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'RunSettings':
        v = read_params(RUN_SPECS, params, where, allow_unknown=True)
        return cls(v['mode'], v['real_time_factor'], v['duration_s'], v['stats_path'])

    def steps(self, period_ns: int) -> int | None:
        """Control periods to fly (None: until stopped)."""
        if self.duration_s <= 0:
            return None
        return int(round(self.duration_s * NS_PER_S / period_ns))


@dataclass(frozen=True)
class LockstepSettings:
    """The ``lockstep.*`` parameters (see their Specs)."""

    participants: tuple[str, ...]
    start_timeout_s: float
    command_timeout_s: float
    resend_after_s: float
    liveness_check_s: float
    absent_for_s: float
    on_timeout: str
    #: The recorder kept within the window, if it is a participant ('' otherwise).
    recorder: str
    recorder_window_ns: int

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'LockstepSettings':
        v = read_params(LOCKSTEP_SPECS, params, where, allow_unknown=True)
        participants = tuple(p for p in v['lockstep.participants'] if p)
        recorder = v['lockstep.recorder'] if v['lockstep.recorder'] in participants else ''
        return cls(participants, v['lockstep.start_timeout_s'], v['lockstep.command_timeout_s'],
                   v['lockstep.resend_after_s'], v['lockstep.liveness_check_s'],
                   v['lockstep.absent_for_s'], v['lockstep.on_timeout'], recorder,
                   int(v['lockstep.recorder_window_s'] * NS_PER_S))
