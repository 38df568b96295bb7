"""A run's parameter overrides (``--set NODE.PARAM=VALUE``, a study's or a tuning grid's
values) checked against the nodes' own declarations before anything runs. No ROS here.

One source of truth: a parameter is known when its node type declares it
(``NodeType.specs()``, the ``Spec`` its core reads it with, so the same type and range) or
when it lies in one of the node's blocks (``scenarios.*``, ``trajectories.*``), which the
node's core then reads as a whole (``NodeType.check_blocks``) from the merged
parameters. A name no node declares is refused with the closest declared names (a typo
never falls back on a default silently), a node the graph does not run with the graph's
node names.
"""
from __future__ import annotations

import difflib
from typing import Any, Mapping

from fmfc_ros.graph.file import Graph
from fmfc_ros.graph.node_types import node_type
from fmfc_ros.params.files import ParameterError

#: How many close names an unknown parameter's message offers.
CLOSEST = 3


def closest_names(name: str, known) -> list[str]:
    """The declared names nearest to ``name`` (difflib's ratio), best first."""
    known = sorted(known)
    close = difflib.get_close_matches(name, known, n=CLOSEST, cutoff=0.6)
    if close:
        return close
    # A typo in the first part of a dotted name: compare the last parts.
    tail = name.rsplit('.', 1)[-1]
    tails = {k.rsplit('.', 1)[-1]: k for k in known}
    return [tails[t] for t in difflib.get_close_matches(tail, list(tails), n=CLOSEST, cutoff=0.6)]


def check_overrides(graph: Graph, overrides: Mapping[str, Mapping[str, Any]],
                    label: str = 'override') -> None:
    """Raise ParameterError (one line, starting with ``label`` and naming node, parameter
    and the accepted values) unless every ``overrides[node][param]`` names a node of
    ``graph`` and a parameter that node declares, with a value its Spec accepts; then the
    blocks the overrides touch are read by their node's core from the merged parameters."""
    nodes = {node.name: node for node in graph.nodes}
    for name, values in overrides.items():
        if name not in nodes:
            raise ParameterError(f'{label} {name}.*: the graph has no node named {name!r}; '
                                 f'nodes: {", ".join(nodes)}')
        if not values:
            continue
        launch = nodes[name]
        kind = node_type(launch.executable)
        specs = kind.specs()
        touched_blocks = False
        for param, value in values.items():
            where = f'{label} {name}.{param}'
            if param in specs:
                specs[param].check(value, f'{label} {name}', param)
            elif kind.in_block(param):
                touched_blocks = True
            else:
                close = closest_names(param, set(specs))
                hint = (f'closest: {", ".join(close)}' if close
                        else f'{name} declares {len(specs)} parameters')
                node = name if name == launch.executable else f'{name} ({launch.executable})'
                raise ParameterError(f'{where}: {node} has no parameter {param!r}; {hint} '
                                     '(fmfc params lists them all)')
        if touched_blocks:
            kind.check_blocks(launch.run_parameters(values), f'{label} {name}')
