"""The summary of one run, the same type whichever way it was flown: ``fmfc simulate``
(the in-process engine), ``fmfc launch`` (the node graph), ``fmfc table`` and the studies.
Its ``as_dict()`` is what ``--json`` prints and what tables store."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any, Mapping


@dataclass(frozen=True)
class RunSummary:
    controller: str                 # position controller
    trajectory: str
    scenario: str
    ise: float                      # m^2 s
    isci: float                     # N^2 s
    rms_error_m: tuple[float, float, float]
    max_abs_error_m: tuple[float, float, float]
    samples: int
    sim_s: float
    wall_s: float
    rejected_inputs: int            # inputs the nodes refused (bad shape, value or stamp)
    #: Why the run ended before its duration (safety limits), or None.
    end_reason: str | None = None
    attitude_controller: str = ''
    #: The airframe flown (``vehicle_name``).
    vehicle: str = ''
    #: Over the graph: lockstep or realtime; '' for the engine.
    mode: str = ''
    out: str | None = None          # the run's output directory (graph runs)
    bag: str | None = None
    #: Per topic, messages the simulator published that the recorder did not receive.
    dropped: Mapping[str, int] = field(default_factory=dict)
    #: The engine's loop: 'compiled' or 'python' ('' over the graph), and why not compiled.
    engine_path: str = ''
    engine_path_reason: str | None = None

    @property
    def real_time_factor(self) -> float | None:
        return self.sim_s / self.wall_s if self.wall_s > 0 else None

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out['rms_error_m'] = list(self.rms_error_m)
        out['max_abs_error_m'] = list(self.max_abs_error_m)
        out['dropped'] = dict(self.dropped)
        out['real_time_factor'] = self.real_time_factor
        return out

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> 'RunSummary':
        known = {f.name for f in fields(cls)}
        kwargs = {k: v for k, v in values.items() if k in known}
        for key in ('rms_error_m', 'max_abs_error_m'):
            kwargs[key] = tuple(kwargs[key])
        return cls(**kwargs)


#: The keys of ``RunSummary.as_dict()``, in order.
SUMMARY_KEYS = tuple(f.name for f in fields(RunSummary)) + ('real_time_factor',)


@dataclass(frozen=True)
class FleetSummary:
    """A fleet's run (``fmfc_ros.graph.fleet``): each vehicle's summary by its name, and why
    the whole run ended early (a vehicle out of its limits, two too close), or None."""

    vehicles: Mapping[str, RunSummary]
    end_reason: str | None
    sim_s: float
    wall_s: float
    mode: str = ''
    out: str | None = None
    bag: str | None = None

    @property
    def real_time_factor(self) -> float | None:
        return self.sim_s / self.wall_s if self.wall_s > 0 else None

    def as_dict(self) -> dict[str, Any]:
        return {'vehicles': {name: s.as_dict() for name, s in self.vehicles.items()},
                'end_reason': self.end_reason, 'sim_s': self.sim_s, 'wall_s': self.wall_s,
                'mode': self.mode, 'out': self.out, 'bag': self.bag,
                'real_time_factor': self.real_time_factor}
