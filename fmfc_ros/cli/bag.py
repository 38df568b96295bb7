"""``fmfc bag ...``: info, play, replay, metrics, plot, compare, recover."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from fmfc_ros.bag.writer import BagError
from fmfc_ros.cli import options
from fmfc_ros.cli.options import CliError


def _open(path: str):
    from fmfc_ros.bag.reader import BagReader
    return BagReader(path)


def _cmd_info(args: argparse.Namespace) -> int:
    from fmfc_ros.offline.analysis import duration_s
    with _open(args.bag) as reader:
        duration = duration_s(reader)
        topics = reader.topics()
        config = reader.run_configuration()
        if args.json:
            print(json.dumps({'path': str(reader.path), 'duration_s': duration,
                              'start_ns': reader.start_ns, 'messages': reader.message_count,
                              'topics': {t.name: {'type': t.type, 'count': t.count}
                                         for t in topics.values()},
                              'publishers': reader.publishers(),
                              'configuration': {k: v for k, v in config.items()
                                                if not k.startswith('publisher/')}},
                             default=str))
            return 0
        print(f'bag:       {reader.path}')
        print(f'file:      {reader.file_path.name} ({reader.file_path.stat().st_size / 1e6:.2f} MB)')
        print(f'duration:  {duration:.3f} s from {reader.start_ns / 1e9:.3f} s')
        print(f'messages:  {reader.message_count}')
        width = max((len(t) for t in topics), default=5)
        print(f'\n{"topic":<{width}}  {"type":<42} {"count":>7} {"rate Hz":>8}')
        for t in sorted(topics.values(), key=lambda t: t.name):
            rate = t.count / duration if duration > 0 else 0.0
            print(f'{t.name:<{width}}  {t.type:<42} {t.count:>7} {rate:>8.1f}')
        publishers = reader.publishers()
        if publishers:
            # (Discovery does not carry a writer's history depth: --json has all it carries.)
            print('\npublishers (node: reliability, durability):')
            for topic in sorted(publishers):
                described = '; '.join(
                    f"{p['node']}: {p['qos'].get('reliability')}, {p['qos'].get('durability')}"
                    for p in publishers[topic])
                print(f'  {topic:<{width}}  {described}')
        run = config.get('run')
        if run:
            print('\nrecorded configuration:')
            for key in ('controller', 'trajectory', 'scenario', 'mode', 'replay_of',
                        'recorded_controller', 'duration_s', 'namespace', 'package_version',
                        'git_commit', 'created_utc', 'command', 'note'):
                if key in run:
                    print(f'  {key:19s} {run[key]}')
        nodes = sorted(name.removeprefix('parameters') for name in config
                       if name.startswith('parameters'))
        if nodes:
            print(f'  {"parameters of":19s} {", ".join(nodes)} (fmfc bag info --json shows them)')
    return 0


def _cmd_metrics(args: argparse.Namespace) -> int:
    from fmfc_ros.offline.analysis import fleet_vehicles, offline_metrics
    with _open(args.bag) as reader:
        vehicles = fleet_vehicles(reader)
        if vehicles and args.vehicle is None:
            return _fleet_metrics(args, reader, vehicles)
        try:
            result, run = offline_metrics(reader, args.vehicle or '')
        except BagError as exc:
            raise CliError(str(exc)) from None
    out = {'bag': args.bag, 'controller': run.get('controller'), 'trajectory': run.get('trajectory'),
           'scenario': run.get('scenario'), **result.as_dict()}
    if args.json:
        print(json.dumps(out))
    else:
        rms = ' '.join(f'{v:.4f}' for v in result.rms_error_m)
        worst = ' '.join(f'{v:.4f}' for v in result.max_abs_error_m)
        print(f"{out['controller']} on {out['trajectory']}, scenario {out['scenario']} "
              f"({result.samples} samples, {result.duration_s:.2f} s), from {args.bag}")
        print(f'ISE                    {result.ise:.4f} m^2 s')
        print(f'ISCI                   {result.isci:.1f} N^2 s')
        print(f'RMS error (x y z)      {rms} m')
        print(f'max |error| (x y z)    {worst} m')
    return 0


def _fleet_metrics(args: argparse.Namespace, reader, vehicles) -> int:
    """A fleet's bag: every vehicle's figures, one row each."""
    from fmfc_ros.offline.analysis import offline_metrics
    rows = {}
    for vehicle in vehicles:
        result, run = offline_metrics(reader, vehicle)
        rows[vehicle] = {'vehicle': run.get('vehicle'), 'controller': run.get('controller'),
                         'trajectory': run.get('trajectory'), 'scenario': run.get('scenario'),
                         **result.as_dict()}
    if args.json:
        print(json.dumps({'bag': args.bag, 'vehicles': rows}))
        return 0
    width = max(len(v) for v in vehicles)
    print(f'{len(vehicles)} vehicles, from {args.bag}')
    print(f'{"vehicle":<{width}}  {"controller":<10} {"samples":>7} {"ISE m^2 s":>10} {"ISCI N^2 s":>11}')
    for vehicle, row in rows.items():
        print(f'{vehicle:<{width}}  {str(row["controller"]):<10} {row["samples"]:>7} '
              f'{row["ise"]:>10.4f} {row["isci"]:>11.1f}')
    return 0


def run_labels(runs: list[tuple[str, dict]]) -> list[str]:
    """Legend labels for ``(bag path, recorded run configuration)`` pairs that tell the
    runs apart: controller and scenario (``fipd nominal``); where two runs agree on both,
    their run directories (the bag's parent, ``runs/A/bag`` -> ``A``), then their paths."""
    def described(path: str, config: dict) -> str:
        run = config.get('run', {})
        parts = [run.get('controller'), run.get('scenario')]
        return ' '.join(str(p) for p in parts if p) or _run_directory(path)

    labels = [described(path, config) for path, config in runs]
    for fallback in (lambda path: _run_directory(path), lambda path: str(path)):
        clashing = {label for label in labels if labels.count(label) > 1}
        labels = [fallback(path) if label in clashing else label
                  for label, (path, _) in zip(labels, runs)]
    return labels


def _run_directory(path: str) -> str:
    """The run a bag belongs to: ``runs/A/bag`` -> ``A`` (a bag elsewhere: its name)."""
    bag = Path(path).resolve()
    return bag.parent.name if bag.name == 'bag' and bag.parent.name else bag.name


PLOTS = ('tracking', 'gains', 'paths')


def _cmd_plot(args: argparse.Namespace) -> int:
    from fmfc_ros.offline.analysis import time_series
    from fmfc_ros.reproduction.plots import plot_gains, plot_paths, plot_tracking
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BagError(f'--out {out} exists and is not a directory')
    configs, series = [], []
    for path in args.bags:
        with _open(path) as reader:
            configs.append((path, reader.run_configuration()))
            series.append(time_series(reader))
    runs = list(zip(run_labels(configs), series))
    name = args.name or ('comparison' if len(runs) > 1 else runs[0][0].replace(' ', '_'))
    if '/' in name or name in ('', '.', '..'):
        raise BagError(f'--name {name!r} must be a file name prefix, without a /')
    targets = [out / f'{name}_{suffix}.png' for suffix in PLOTS]
    for target in targets:
        if target.exists() and not args.force:
            raise BagError(f'{target} exists; pass --force to overwrite it')
    out.mkdir(parents=True, exist_ok=True)
    files = [plot(runs, target)
             for target, plot in zip(targets, (plot_tracking, plot_gains, plot_paths))]
    for f in files:
        print(f)
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from fmfc_ros.offline.analysis import offline_metrics
    rows = []
    for path in args.bags:
        with _open(path) as reader:
            result, run = offline_metrics(reader)
        rows.append({'bag': path, 'controller': run.get('controller', '?'),
                     'trajectory': run.get('trajectory', '?'), 'scenario': run.get('scenario', '?'),
                     **result.as_dict()})
    if args.json:
        print(json.dumps(rows))
        return 0
    print('| bag | controller | trajectory | scenario | ISE (m^2 s) | ISCI (N^2 s) | RMS x y z (m) | max x y z (m) |')
    print('|---|---|---|---|---|---|---|---|')
    for r in rows:
        rms = ' '.join(f'{v:.4f}' for v in r['rms_error_m'])
        worst = ' '.join(f'{v:.3f}' for v in r['max_abs_error_m'])
        print(f"| {r['bag']} | {r['controller']} | {r['trajectory']} | {r['scenario']} | "
              f"{r['ise']:.4f} | {r['isci']:.1f} | {rms} | {worst} |")
    return 0


def _cmd_recover(args: argparse.Namespace) -> int:
    from fmfc_ros.bag.recover import recover
    print(recover(args.bag).describe())
    return 0


def _cmd_play(args: argparse.Namespace) -> int:
    """Select and check everything first (a bad option is one line, exit 2), then play
    until the end or SIGINT/SIGTERM (exit 0 either way), as every DDS process of the
    package starts and stops (``fmfc_ros.runtime.process.run_ros_process``)."""
    from fmfc_ros.bag.selection import check_rate, check_wait, parse_patterns, select_topics
    from fmfc_ros.runtime import stop
    from fmfc_ros.runtime.process import run_ros_process
    check_wait(args.wait_for_subscribers)
    if args.wait_for and not args.wait_for_subscribers:
        raise BagError('--wait-for NODE needs --wait-for-subscribers S (how long to wait)')
    rate = check_rate(args.rate)
    include = parse_patterns('--topics', args.topics)
    exclude = parse_patterns('--exclude', args.exclude)
    with _open(args.bag) as reader:   # a bag that cannot be played is refused before DDS
        select_topics(reader.topics(), include, exclude, args.clock)
    options.stop_before_running()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    opened: dict = {}

    def prepare() -> None:
        """The bag and the selection, before any participant exists."""
        opened['reader'] = reader = _open(args.bag)
        opened['selection'] = selection = select_topics(reader.topics(), include, exclude,
                                                        args.clock)
        for text in selection.unused_excludes:
            print(f'fmfc bag play: note: --exclude {text} matches no topic of the bag',
                  file=sys.stderr, flush=True)
        with stop.deferred():   # imports are never cut in the middle (runtime.stop)
            from fmfc_ros.nodes import bag_player
        opened['module'] = bag_player

    def build():
        bag_player = opened['module']
        options = bag_player.PlayOptions(rate=rate, clock=args.clock, loop=args.loop,
                                         wait_for_subscribers_s=args.wait_for_subscribers,
                                         wait_for_nodes=tuple(args.wait_for or ()))
        return bag_player.BagPlayer(opened['reader'], opened['selection'].topics, options)

    def play(player) -> None:
        finished = player.play()
        what = f'{sum(player.published.values())} messages on {len(player.published)} topics'
        if args.clock:
            what += f' and {player.clock_ticks} /clock ticks'
        if args.loop:
            what += f' ({player.passes} complete passes)'
        opened['played'] = True
        print(f'played {what}' if finished
              else f'stopped by {stop.signal_name() or "a stop"} after {what}', flush=True)

    try:
        code = run_ros_process('fmfc bag play', build, play,
                               args=['fmfc', '--ros-args', *(args.ros_args or [])],
                               destroy=lambda player: player.destroy_node(), prepare=prepare)
    finally:
        if 'reader' in opened:
            opened['reader'].close()
    if code == 0 and 'played' not in opened and stop.requested():
        print(f'stopped by {stop.signal_name() or "a stop"} before playing', flush=True)
    return code


def _cmd_replay(args: argparse.Namespace) -> int:
    from fmfc_ros.offline.analysis import offline_metrics
    from fmfc_ros.bag.reader import BagReader
    from fmfc_ros.offline.replay import describe, replay_bag, report_json
    report = replay_bag(args.bag, args.controller, args.out, args.force)
    with BagReader(report.out) as reader:
        metrics, _ = offline_metrics(reader)
    print(report_json(report, metrics) if args.json else describe(report, metrics))
    return 0


def add_bag_commands(sub) -> None:
    bag = sub.add_parser('bag', help='read, replay and analyse bags')
    bag_sub = bag.add_subparsers(dest='bag_command', metavar='BAG_COMMAND', required=True)

    p = bag_sub.add_parser('info', help='topics, types, counts, rates, duration, configuration')
    p.add_argument('bag')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_cmd_info)

    p = bag_sub.add_parser('play', help='republish with the original timing')
    p.add_argument('bag')
    p.add_argument('--rate', type=options.PLAY_RATE, default=1.0, help='speed factor (default 1)')
    p.add_argument('--clock', action='store_true', help='publish /clock from the bag\'s time')
    p.add_argument('--topics', nargs='+', metavar='REGEX', help='topics to play (default all)')
    p.add_argument('--exclude', nargs='+', metavar='REGEX', help='topics not to play')
    p.add_argument('--loop', action='store_true', help='play again and again')
    p.add_argument('--wait-for-subscribers', type=options.WAIT_S, default=0.0, metavar='S',
                   help='wait up to S seconds for every topic to have a subscriber, every '
                   'subscriber seen to be matched, and no change for 1 s')
    p.add_argument('--wait-for', nargs='+', metavar='NODE',
                   help='with --wait-for-subscribers: also for these nodes to subscribe '
                   '(refused after S seconds without them)')
    p.add_argument('--ros-args', nargs=argparse.REMAINDER, help='ROS arguments for the player')
    p.set_defaults(func=_cmd_play)

    p = bag_sub.add_parser('replay', help='a run\'s recorded inputs through a position '
                           'controller, in process: commands against the recorded ones')
    p.add_argument('bag')
    p.add_argument('--controller', required=True, metavar='NAME',
                   help='position controller type (fipd, ipd, fuzzy_pid, or a plugin\'s)')
    p.add_argument('--out', default=None, help='the replay bag (default: beside BAG, '
                   '<BAG>-replay-<NAME>)')
    p.add_argument('--force', action='store_true', help='overwrite an existing replay bag')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_cmd_replay)

    p = bag_sub.add_parser('metrics', help='ISE, ISCI, RMS and max errors recomputed offline')
    p.add_argument('bag')
    p.add_argument('--vehicle', default=None, metavar='NAME',
                   help="a fleet's bag: this vehicle's figures only (default: every vehicle's)")
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_cmd_metrics)

    p = bag_sub.add_parser('plot', help='figures like the paper\'s 9, 10 and 11')
    p.add_argument('bags', nargs='+', metavar='BAG')
    p.add_argument('--out', default='.', help='directory for the PNG files')
    p.add_argument('--name', default=None, help='file name prefix')
    p.add_argument('--force', action='store_true', help='overwrite existing figures')
    p.set_defaults(func=_cmd_plot)

    p = bag_sub.add_parser('compare', help='the metrics of several runs side by side')
    p.add_argument('bags', nargs='+', metavar='BAG')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=_cmd_compare)

    p = bag_sub.add_parser('recover', help='rebuild index and metadata.yaml after a crash')
    p.add_argument('bag')
    p.set_defaults(func=_cmd_recover)


__all__ = ['add_bag_commands']
