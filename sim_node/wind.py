"""Wind: an air-velocity field and RotorS's constant-force wind with a gust.

``sample(t_s)`` returns the air velocity (m/s, world ENU) that enters every aerodynamic
term of the plant (rotor drag, rolling moment, airframe drag) and an external force (N,
world) applied at the centre of gravity. The field is uniform in space; it varies in
time only.

Models (``model`` parameter):
- ``none``: still air.
- ``air_velocity``: mean + sinusoidal oscillation + discrete "1 - cos" gusts (the shape
  of MIL-F-8785C) whose onsets are drawn once from ``seed``. The paper's wind scenario
  (Sec. 5.2: time-varying along x, constant along y; its Figure 8 is missing) is an
  instance in ``config/scenarios.yaml``.
- ``rotors_force``: RotorS's gazebo_wind_plugin: a constant force along a direction plus
  a gust force between ``gust_start_s`` and ``gust_start_s + gust_duration_s``; the mean
  wind speed it advertises (``wind_speed_m_s``) is the air velocity for the rotor drag.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec, read_params

WIND_MODELS = ('none', 'air_velocity', 'rotors_force')

WIND_SPECS = {
    'none': (),
    'air_velocity': (
        Spec('mean_m_s', 'float[]', 'mean air velocity (world x, y, z)', 'm/s',
             low=-100.0, high=100.0, length=3),
        Spec('oscillation_amplitude_m_s', 'float[]', 'amplitude of the sinusoidal part per axis',
             'm/s', low=0.0, high=100.0, length=3),
        Spec('oscillation_period_s', 'float', 'period of the sinusoidal part', 's',
             low=0.0, low_open=True, high=1.0e6),
        Spec('gust_peak_m_s', 'float[]', 'peak air velocity of each 1-cos gust per axis', 'm/s',
             low=-100.0, high=100.0, length=3),
        Spec('gust_duration_s', 'float', 'duration of each gust', 's',
             low=0.0, low_open=True, high=1.0e6),
        Spec('gust_count', 'int', 'number of gusts', '', low=0, high=1000),
        Spec('gust_window_s', 'float[]', 'interval [start, end] in which gusts start and end', 's',
             low=0.0, high=1.0e6, length=2),
        Spec('seed', 'int', 'seed of the gust onset times', '', low=0, high=2**31 - 1),
    ),
    'rotors_force': (
        Spec('force_mean_n', 'float', 'constant wind force magnitude', 'N', low=0.0, high=1000.0),
        Spec('direction', 'float[]', 'wind force direction (normalised)', '', low=-1.0, high=1.0,
             length=3),
        Spec('gust_force_mean_n', 'float', 'gust force magnitude', 'N', low=0.0, high=1000.0),
        Spec('gust_direction', 'float[]', 'gust force direction (normalised)', '', low=-1.0,
             high=1.0, length=3),
        Spec('gust_start_s', 'float', 'gust start time', 's', low=0.0, high=1.0e6),
        Spec('gust_duration_s', 'float', 'gust duration', 's', low=0.0, high=1.0e6),
        Spec('wind_speed_m_s', 'float[]', 'air velocity seen by the rotors (world)', 'm/s',
             low=-100.0, high=100.0, length=3),
    ),
}


class Wind:
    """Still air; the base of every wind model."""

    name = 'none'

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Air velocity (n, 3) m/s and external force (n, 3) N at times ``t_s`` (n,)."""
        t = np.asarray(t_s, dtype=np.float64)
        zeros = np.zeros(t.shape + (3,))
        return zeros, zeros.copy()

    def describe(self) -> dict[str, Any]:
        return {'model': self.name}


@dataclass(frozen=True)
class AirVelocityWind(Wind):
    mean_m_s: tuple[float, float, float]
    oscillation_amplitude_m_s: tuple[float, float, float]
    oscillation_period_s: float
    gust_peak_m_s: tuple[float, float, float]
    gust_duration_s: float
    gust_onsets_s: tuple[float, ...]
    name = 'air_velocity'

    @classmethod
    def from_values(cls, v: Mapping[str, Any], where: str) -> 'AirVelocityWind':
        start, end = v['gust_window_s']
        if v['gust_count'] and end - start < v['gust_duration_s']:
            raise ParameterError(f'{where}: gust_window_s {list(v["gust_window_s"])} is shorter '
                                 f'than gust_duration_s {v["gust_duration_s"]}')
        rng = np.random.default_rng(v['seed'])
        onsets = np.sort(rng.uniform(start, end - v['gust_duration_s'], v['gust_count']))
        return cls(v['mean_m_s'], v['oscillation_amplitude_m_s'], v['oscillation_period_s'],
                   v['gust_peak_m_s'], v['gust_duration_s'], tuple(float(x) for x in onsets))

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t_s, dtype=np.float64)[..., None]
        air = (np.asarray(self.mean_m_s)
               + np.asarray(self.oscillation_amplitude_m_s)
               * np.sin(2.0 * math.pi * t / self.oscillation_period_s))
        for onset in self.gust_onsets_s:
            phase = (t - onset) / self.gust_duration_s
            shape = np.where((phase >= 0.0) & (phase <= 1.0),
                             0.5 * (1.0 - np.cos(2.0 * math.pi * phase)), 0.0)
            air = air + shape * np.asarray(self.gust_peak_m_s)
        return air, np.zeros_like(air)

    def describe(self) -> dict[str, Any]:
        return {'model': self.name, 'mean_m_s': list(self.mean_m_s),
                'oscillation_amplitude_m_s': list(self.oscillation_amplitude_m_s),
                'oscillation_period_s': self.oscillation_period_s,
                'gust_peak_m_s': list(self.gust_peak_m_s), 'gust_duration_s': self.gust_duration_s,
                'gust_onsets_s': list(self.gust_onsets_s)}


@dataclass(frozen=True)
class RotorsForceWind(Wind):
    force_mean_n: float
    direction: tuple[float, float, float]
    gust_force_mean_n: float
    gust_direction: tuple[float, float, float]
    gust_start_s: float
    gust_duration_s: float
    wind_speed_m_s: tuple[float, float, float]
    name = 'rotors_force'

    @classmethod
    def from_values(cls, v: Mapping[str, Any], where: str) -> 'RotorsForceWind':
        def unit(key: str) -> tuple[float, float, float]:
            d = np.asarray(v[key], dtype=np.float64)
            norm = float(np.linalg.norm(d))
            if norm == 0.0:
                raise ParameterError(f'{where}: parameter {key!r} = {list(v[key])} has zero length')
            return tuple(float(x) for x in d / norm)
        return cls(v['force_mean_n'], unit('direction'), v['gust_force_mean_n'],
                   unit('gust_direction'), v['gust_start_s'], v['gust_duration_s'],
                   v['wind_speed_m_s'])

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t_s, dtype=np.float64)[..., None]
        force = self.force_mean_n * np.asarray(self.direction) * np.ones_like(t)
        in_gust = (t >= self.gust_start_s) & (t < self.gust_start_s + self.gust_duration_s)
        force = force + np.where(in_gust, self.gust_force_mean_n, 0.0) * np.asarray(self.gust_direction)
        air = np.asarray(self.wind_speed_m_s) * np.ones_like(t)
        return air, force

    def describe(self) -> dict[str, Any]:
        return {'model': self.name, 'force_mean_n': self.force_mean_n,
                'direction': list(self.direction), 'gust_force_mean_n': self.gust_force_mean_n,
                'gust_direction': list(self.gust_direction), 'gust_start_s': self.gust_start_s,
                'gust_duration_s': self.gust_duration_s, 'wind_speed_m_s': list(self.wind_speed_m_s)}


MODEL_SPEC = Spec('model', 'str', 'wind model', choices=WIND_MODELS)


def wind_from_params(params: Mapping[str, Any], where: str, prefix: str) -> Wind:
    """Build the wind model described under ``prefix``: ``<prefix>model`` and its fields,
    each field it leaves out from ``<prefix><model>.<field>`` (the scenarios' defaults,
    ``scenarios.defaults.wind.<model>.*``, brought in by the scenario's block)."""
    model = MODEL_SPEC.check(params.get(prefix + 'model'), where, prefix + 'model')
    model_prefix = f'{prefix}{model}.'
    fields = {prefix + k[len(model_prefix):]: v for k, v in params.items()
              if k.startswith(model_prefix)}
    fields.update({k: v for k, v in params.items() if k.startswith(prefix)
                   and not any(k.startswith(f'{prefix}{m}.') for m in WIND_MODELS)})
    values = read_params(WIND_SPECS[model] + (MODEL_SPEC,), fields, where, prefix)
    if model == 'air_velocity':
        return AirVelocityWind.from_values(values, where)
    if model == 'rotors_force':
        return RotorsForceWind.from_values(values, where)
    return Wind()
