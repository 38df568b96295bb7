"""``fmfc params`` (every node's parameters as Markdown) and ``fmfc foxglove-layout`` (the
Foxglove layout of a live flight): documents generated from the node types."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fmfc_ros.cli import options


def _cmd_params(args: argparse.Namespace) -> int:
    from fmfc_ros.graph.parameter_docs import markdown
    options.output_file('--output', Path(args.output) if args.output else None, args.force)
    text = markdown()
    if args.output:
        Path(args.output).write_text(text)
    else:
        print(text)
    return 0


def foxglove_layout_inputs(namespace: str) -> dict[str, Any]:
    """The arguments of ``fmfc_ros.foxglove.layout.layout`` but the namespace, from the node
    types' defaults: the foxglove bridge's parameters under ``namespace``, and the fields of
    position_controller/state under each position controller (built-in or plugin) and of
    attitude_controller/state, both under the layout's default namespace."""
    from fmfc_ros.control.registry import position_controller_names
    from fmfc_ros.foxglove.layout import DEFAULT_NAMESPACE
    from fmfc_ros.graph.node_types import node_type
    from fmfc_ros.loops.attitude import AttitudeLoop
    from fmfc_ros.loops.position import PositionLoop
    from fmfc_ros.messages.wire import ATTITUDE_THRUST_NAMES
    bridge = node_type('foxglove_bridge').defaults(namespace)
    position_states = {}
    for name in position_controller_names():
        params = node_type('position_controller').defaults(DEFAULT_NAMESPACE)
        params['controller_type'] = name
        position_states[name] = PositionLoop(params, 'layout').state_names
    attitude = node_type('attitude_controller').defaults(DEFAULT_NAMESPACE)
    return {'bridge': bridge, 'position_states': position_states,
            'attitude_states': AttitudeLoop(attitude, 'layout').state_names,
            'command_names': ATTITUDE_THRUST_NAMES}


def _cmd_foxglove_layout(args: argparse.Namespace) -> int:
    from fmfc_ros.foxglove.layout import layout_text
    options.output_file('--output', Path(args.output) if args.output else None, args.force)
    text = layout_text(namespace=args.namespace, **foxglove_layout_inputs(args.namespace))
    if args.output:
        Path(args.output).write_text(text)
    else:
        print(text, end='')
    return 0


def add_parsers(sub) -> None:
    """``params`` and ``foxglove-layout``."""
    params = sub.add_parser('params', help='every node\'s parameters as Markdown')
    params.add_argument('--markdown', action='store_true', help='(the only format)')
    params.add_argument('--output', metavar='FILE', help='write to FILE (docs/parameters.md)')
    params.add_argument('--force', action='store_true', help='overwrite an existing FILE')
    params.set_defaults(func=_cmd_params)

    layout = sub.add_parser('foxglove-layout', help='the Foxglove layout of a live flight '
                            '(config/foxglove_layout.json, docs/foxglove.md)')
    layout.add_argument('--namespace', type=options.ros_namespace, default='hummingbird',
                        help="the graph's namespace, as given to fmfc launch ('' for the root)")
    layout.add_argument('--output', metavar='FILE', help='write to FILE instead of stdout')
    layout.add_argument('--force', action='store_true', help='overwrite an existing FILE')
    layout.set_defaults(func=_cmd_foxglove_layout)
