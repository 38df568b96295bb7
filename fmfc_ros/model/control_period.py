"""The control period every node shares (``loop.control_rate_hz`` in config/loop.yaml)."""
from __future__ import annotations

from typing import Any, Mapping

from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.samples import NS_PER_S
from fmfc_ros.params.spec import Spec, read_params

STAMP_LEAD_SPEC = Spec('loop.max_stamp_lead_s', 'float', 'largest lead of an input\'s stamp over '
                       'the node\'s clock', 's', low=0.0, low_open=True, high=3600.0)
CONTROL_RATE_SPEC = Spec('loop.control_rate_hz', 'float', 'odometry, reference, control and '
                         'metrics rate of the loop', 'Hz', low=1.0, high=1.0e4)


def control_period_ns(params: Mapping[str, Any], where: str) -> int:
    """The control period in whole nanoseconds (refused if the rate does not give one)."""
    rate = read_params((CONTROL_RATE_SPEC,), params, where, allow_unknown=True)['loop.control_rate_hz']
    period = NS_PER_S / rate
    if period != int(period):
        raise ParameterError(f'{where}: parameter \'loop.control_rate_hz\' = {rate} does not give '
                             'a whole number of nanoseconds per period')
    return int(period)


class StampLead:
    """How far ahead of a node's clock an input's stamp may be (``loop.max_stamp_lead_s``):
    a stamp further ahead is from a clock that is not the graph's (or a bug) and refused."""

    def __init__(self, lead_ns: int) -> None:
        self.lead_ns = lead_ns

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str) -> 'StampLead':
        lead_s = read_params((STAMP_LEAD_SPEC,), params, where, allow_unknown=True)['loop.max_stamp_lead_s']
        return cls(int(round(lead_s * 1e9)))

    def refusal(self, stamp_ns: int, now_ns: int) -> str | None:
        """Why ``stamp_ns`` is refused at clock ``now_ns``, or None (never before the clock
        has started: ``now_ns`` 0)."""
        if now_ns > 0 and stamp_ns > now_ns + self.lead_ns:
            return (f'stamp {stamp_ns / 1e9:.3f} s is more than {self.lead_ns / 1e9:g} s '
                    f'ahead of the clock ({now_ns / 1e9:.3f} s; loop.max_stamp_lead_s)')
        return None
