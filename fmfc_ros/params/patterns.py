"""Topic filters from parameters: regular expressions on full topic names, an include
list and an exclude list (the recorder's ``record_*``, the Foxglove bridge's
``serve_*``). A pattern that is not a regular expression is a ParameterError naming the
parameter. No ROS here."""
from __future__ import annotations

import re
from typing import Iterable

from fmfc_ros.params.files import ParameterError


def compile_pattern(pattern: str, parameter: str) -> re.Pattern:
    """``pattern`` compiled, or a ParameterError naming ``parameter``."""
    try:
        return re.compile(pattern)
    except re.error as exc:
        raise ParameterError(f'parameter {parameter!r}: {pattern!r} is not a regular '
                             f'expression ({exc})') from exc


class TopicFilter:
    """A full topic name is wanted when an include pattern matches it whole and no
    exclude pattern does."""

    def __init__(self, include: Iterable[str], exclude: Iterable[str],
                 include_parameter: str, exclude_parameter: str) -> None:
        self._include = [compile_pattern(p, include_parameter) for p in include]
        self._exclude = [compile_pattern(p, exclude_parameter) for p in exclude]

    def __call__(self, topic: str) -> bool:
        return (any(p.fullmatch(topic) for p in self._include)
                and not any(p.fullmatch(topic) for p in self._exclude))
