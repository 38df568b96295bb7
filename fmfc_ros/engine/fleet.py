"""A fleet in one process: every vehicle's engine stepped side by side, one control
period at a time, as the simulator steps the vehicles of one world. No ROS here.

Each vehicle flies its own ``RunSpec`` (``fmfc_ros.graph.fleet.Fleet.run_specs``) with the
loop cores of a one-vehicle run, so a vehicle's figures are those of ``Engine`` flying it
alone; the fleet adds the world's rules after every period: a vehicle out of its safety
limits, or two closer than ``safety.min_separation_m`` (``sim_node.separation``), end
the run for every vehicle, with the reason naming them.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from fmfc_ros.engine.flight import Engine, RunResult
from fmfc_ros.graph.fleet import Fleet, check_fleet
from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.model.samples import seconds
from fmfc_ros.model.summary import FleetSummary
from sim_node.separation import SeparationMonitor


@dataclass
class FleetResult:
    names: tuple[str, ...]
    results: tuple[RunResult, ...]
    end_reason: str | None
    wall_s: float
    sim_s: float

    def summary(self) -> FleetSummary:
        return FleetSummary({n: r.summary() for n, r in zip(self.names, self.results)},
                            self.end_reason, self.sim_s, self.wall_s)


class FleetEngine:
    def __init__(self, fleet: Fleet, base: RunSpec) -> None:
        """Every vehicle's engine built (ParameterError on a bad fleet, before any flies)."""
        self.fleet = fleet
        self.specs = check_fleet(fleet, base)
        # Stepped side by side (the world's rules after every period): the loop cores'
        # path, which each vehicle's summary says (engine_path, engine_path_reason).
        self.engines = [Engine(spec, path='python') for spec in self.specs]
        for engine in self.engines:
            engine.path_reason = ('a fleet steps its vehicles side by side (separation, one '
                                  'end for all): the loop cores')
        periods = {e.period_ns for e in self.engines}
        if len(periods) != 1:
            raise ValueError(f'{fleet.source}: the vehicles have different control periods')
        self.steps = max(e.steps for e in self.engines)
        self.monitor = SeparationMonitor.from_params(node_parameters(self.specs[0])['sim_node'],
                                                     fleet.source)

    def run(self) -> FleetResult:
        names = self.fleet.names
        for engine in self.engines:
            engine.start()
        period_ns = self.engines[0].period_ns
        end_reason, steps = None, self.steps
        start = time.perf_counter()
        for k in range(self.steps):
            for name, engine in zip(names, self.engines):
                if not engine.step(k):
                    end_reason = end_reason or f'{name}: {engine.end_reason}'
            if end_reason is None:
                end_reason = self.monitor.violation(
                    names, [e.plant.truth().position_m for e in self.engines], (k + 1) * period_ns)
            if end_reason is not None:
                steps = k + 1
                break
        wall = time.perf_counter() - start
        results = tuple(e.result(wall) for e in self.engines)
        return FleetResult(names, results, end_reason, wall, seconds(steps * period_ns))


def simulate_fleet(fleet: Fleet, base: RunSpec) -> FleetResult:
    return FleetEngine(fleet, base).run()
