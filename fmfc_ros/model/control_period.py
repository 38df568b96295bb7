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
