"""Named blocks of parameters: ``<root>.names`` lists them, ``<root>.<name>.*`` holds each
(``scenarios.wind.*``, ``trajectories.square.*``), and ``<root>.defaults.*`` what a block
leaves out, so that every default lives in the parameter files (config/) and none in
code. No ROS here."""
from __future__ import annotations

from typing import Any, Mapping

from fmfc_ros.params.files import ParameterError
from fmfc_ros.params.spec import Spec

#: The block of defaults; no named block may take its name.
DEFAULTS = 'defaults'


def block_names(params: Mapping[str, Any], root: str, where: str, what: str) -> tuple[str, ...]:
    """``<root>.names``, checked (``what``: what a block is, for the messages)."""
    key = f'{root}.names'
    if key not in params:
        raise ParameterError(f'{where}: missing parameter {key} (the list of {what}s)')
    names = Spec(key, 'str[]', f'{what}s defined').check(params[key], where)
    if DEFAULTS in names:
        raise ParameterError(f'{where}: parameter {key!r} names {DEFAULTS!r}, which holds the '
                             f'defaults of every {what}: choose another name')
    return names


def named_block(params: Mapping[str, Any], root: str, name: str, where: str, what: str,
                defaults: str = '') -> dict[str, Any]:
    """Block ``name`` of ``root`` as ``{'<root>.<name>.<key>': value}``, each key it leaves
    out taken from ``<root>.defaults.<defaults><key>`` (``defaults``: a sub-block of the
    defaults, e.g. a trajectory type's, ending with a dot)."""
    names = block_names(params, root, where, what)
    if name not in names:
        raise ParameterError(f'{where}: unknown {what} {name!r}; valid: {", ".join(names)}')
    prefix = f'{root}.{name}.'
    default_prefix = f'{root}.{DEFAULTS}.{defaults}'
    block = {prefix + k[len(default_prefix):]: v for k, v in params.items()
             if k.startswith(default_prefix)}
    block.update({k: v for k, v in params.items() if k.startswith(prefix)})
    return block
