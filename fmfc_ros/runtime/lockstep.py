"""The lockstep protocol over DDS: each participant's start report, and the simulator's
coordinator (the start handshake, the wait for each step's motor command with resends and
liveness checks, the recorder window).

The rules are plain data and functions (``runtime.handshake``: what a report holds and
when every edge can carry a sample; ``runtime.liveness``: when a node missing from the
graph is gone); this module feeds them from the node's graph queries and subscriptions.
The settings are the simulator's parameters (``sim_node.stepping.LockstepSettings``).
"""
from __future__ import annotations

import time
from collections import Counter
from typing import Callable, Iterable

import rclpy.clock
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import String

from fmfc_ros.messages.wire import from_time
from fmfc_ros.model.samples import NS_PER_S, seconds
from fmfc_ros.runtime.executor import Spinner, running
from fmfc_ros.runtime.handshake import (Report, describe_missing, output_report,
                                        unmatched_edges, waiting_for)
from fmfc_ros.runtime.liveness import AbsenceWatch
from fmfc_ros.runtime.process import NodeFailure
from sim_node.stepping import LockstepSettings

#: How often a participant looks at its inputs and writers until the run starts.
REPORT_PERIOD_S = 0.02
#: A participant sends its report again this often (wall time) until the run starts.
REPORT_AGAIN_S = 1.0
#: How often (wall time) the simulator looks for another publisher of /clock in a run.
CLOCK_CHECK_PERIOD_S = 1.0


def handshake_report(node, ready: bool, waiting: tuple[str, ...] = ()) -> Report:
    """``node``'s part of the start handshake (see ``runtime.handshake``): its readers on
    each input, and whether each of its latched writers matched every reader it sees."""
    ready_topic = node.resolve_topic_name(node.topic('lockstep_ready'))
    inputs = Counter(s.topic_name for s in node.subscriptions if s.topic_name != ready_topic)
    outputs = {}
    for publisher in node.latched:
        topic = publisher.topic_name
        if topic == ready_topic:
            continue
        readers = Counter(f'{info.node_namespace.rstrip("/")}/{info.node_name}'
                          for info in node.get_subscriptions_info_by_topic(topic))
        outputs[topic] = output_report(publisher.get_subscription_count(), readers)
    return Report(node.get_fully_qualified_name(), ready, dict(inputs), outputs, waiting)


class LockstepParticipant:
    """Report on ``lockstep/ready``, whenever the report changes until the run has
    started, whether a publisher of every topic in ``topics`` has been discovered (and
    ``also()`` holds; ``also_name`` says what it checks), the node's readers, and whether
    its writers have matched every reader they can see. The report is latched: a
    simulator that subscribes later gets it."""

    def __init__(self, node, topics: Iterable[str], also: Callable[[], bool] | None = None,
                 also_name: str = '') -> None:
        self._node = node
        self._topics = [node.resolve_topic_name(t) for t in topics]
        self._also = also
        self._also_name = also_name or 'its own start check'
        self._publisher = node.latched_publisher(String, 'lockstep_ready')
        self._last = ''
        self._last_sent_s = 0.0
        self._timer = node.create_timer(REPORT_PERIOD_S, self._check, clock=rclpy.clock.Clock(
            clock_type=rclpy.clock.ClockType.STEADY_TIME))

    def _check(self) -> None:
        node = self._node
        if node.get_parameter('use_sim_time').value and node.get_clock().now().nanoseconds > 0:
            self._timer.cancel()   # the run has started
            return
        unseen = [t for t in self._topics if node.count_publishers(t) == 0]
        own_check = None if self._also is None or self._also() else self._also_name
        text = handshake_report(node, not unseen and own_check is None,
                                waiting_for(unseen, own_check)).to_json()
        now = time.monotonic()
        if text != self._last or now - self._last_sent_s >= REPORT_AGAIN_S:
            # Again every REPORT_AGAIN_S, changed or not: a start once timed out with a
            # participant in the graph whose report never reached the simulator (cause not
            # found; the report is latched and re-sent on a match), which this covers.
            self._last, self._last_sent_s = text, now
            self._publisher.publish(String(data=text))


class LockstepCoordinator:
    """The simulator's side of the protocol (see the module docstring). ``stats``: the
    simulator's counters (``command_timeouts``, ``odometry_resent``), updated here."""

    def __init__(self, node, settings: LockstepSettings, spinner: Spinner, stats: dict) -> None:
        self._node = node
        self.settings = settings
        self._spinner = spinner
        self._stats = stats
        self._reports: dict[str, Report] = {}
        self.recorder_stamp_ns = -1
        self._next_clock_check_s = 0.0
        node.create_subscription(String, node.topic('lockstep_ready'), self._on_report,
                                 node.input_qos(50))
        node.create_subscription(DiagnosticArray, node.topic('metrics'), self._on_metrics,
                                 node.input_qos())

    # -- inputs --------------------------------------------------------------------------
    def _on_report(self, msg: String) -> None:
        report = Report.from_json(msg.data)
        self._reports[report.node] = report

    def _on_metrics(self, msg: DiagnosticArray) -> None:
        self.recorder_stamp_ns = max(self.recorder_stamp_ns, from_time(msg.header.stamp))

    # -- the start -------------------------------------------------------------------------
    def _report_of(self, name: str) -> Report | None:
        ns = self._node.get_namespace().rstrip('/')
        return self._reports.get(f'{ns}/{name}') or self._reports.get(name)

    def _missing(self, names) -> list[str]:
        """Participants not ready yet."""
        return [n for n in names if not (r := self._report_of(n)) or not r.ready]

    def _blocked(self, names) -> list[str]:
        """Edges of the graph that cannot carry a sample yet (``runtime.handshake``)."""
        reports = {r.node: r for r in (self._report_of(n) for n in names) if r is not None}
        me = handshake_report(self._node, True)
        reports[me.node] = me
        return unmatched_edges(reports)

    def wait_for_participants(self) -> None:
        """Until every participant is ready and every edge matched (NodeFailure naming
        who and what is missing after ``start_timeout_s``)."""
        participants = self.settings.participants
        timeout = self.settings.start_timeout_s

        def ready() -> bool:
            self.refuse_another_clock()
            return not self._missing(participants) and not self._blocked(participants)
        ok = self._spinner.spin_until(ready, timeout)
        if not running():
            return
        if not ok:
            missing = self._missing(participants)
            if missing:
                # Whether each is in the graph at all tells a node that never came up
                # (stuck starting, crashed) from one whose handshake did not complete, and
                # its last report what it waits for.
                absent = self._absent_after_a_span(missing)
                named = [describe_missing(n, self._report_of(n), n not in absent,
                                          self._reports_from(n)) for n in missing]
                raise NodeFailure(f'lockstep start: no ready announcement from '
                                  f'{", ".join(named)} within {timeout:g} s')
            raise NodeFailure(f'lockstep start: within {timeout:g} s these publishers did not '
                              f'match their subscribers: {"; ".join(self._blocked(participants))}')
        self._node.get_logger().info(f'participants ready: {", ".join(participants) or "(none)"}')

    def _reports_from(self, name: str) -> bool:
        """Whether discovery shows ``name`` publishing on the start handshake's topic (for
        the time-out message: a report sent but not received, or never sent)."""
        topic = self._node.resolve_topic_name(self._node.topic('lockstep_ready'))
        return any(name in (info.node_name, f'{info.node_namespace.rstrip("/")}/{info.node_name}')
                   for info in self._node.get_publishers_info_by_topic(topic))

    def refuse_another_clock(self) -> None:
        """One world has one clock: NodeFailure naming any other node that publishes
        ``/clock`` on this domain (a second simulator, a bag player), before t = 0."""
        me = self._node.get_fully_qualified_name()
        others = sorted({f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                         for i in self._node.get_publishers_info_by_topic('/clock')} - {me})
        if others:
            raise NodeFailure(f'another node publishes /clock on this domain: {", ".join(others)}; '
                              'one world has one simulator (fly many vehicles in one with '
                              '--fleet or --vehicles, or give each graph its own ROS_DOMAIN_ID, '
                              'fmfc launch --domain-id)')

    def watch_clock(self) -> None:
        """During the run, every ``CLOCK_CHECK_PERIOD_S`` of wall time:
        ``refuse_another_clock`` (discovery may show another simulator only after the start
        handshake is through: its /clock reaches every node of the graph)."""
        now = time.monotonic()
        if now >= self._next_clock_check_s:
            self._next_clock_check_s = now + CLOCK_CHECK_PERIOD_S
            self.refuse_another_clock()

    def _absent_after_a_span(self, names: list[str]) -> set[str]:
        """Those of ``names`` missing from every graph check for ``absent_for_s``
        (``runtime.liveness``'s rule): one check could not tell a node that never came up
        from one whose discovery was late on a loaded machine (a CI run named a probe that
        had been up all along "not in the graph" after a 3 s start)."""
        absence = AbsenceWatch(self.settings.absent_for_s)
        gone: list[str] = []

        def settled() -> bool:
            nonlocal gone
            missing_now = [n for n in self.absent_nodes() if n in names]
            gone = absence.gone(missing_now, time.monotonic())
            return len(gone) == len(missing_now)
        self._spinner.spin_until(settled, absence.absent_for_s + 0.5)
        return set(gone)

    def absent_nodes(self) -> list[str]:
        """Participants not in the graph at this check (by name, or by full name for a
        fleet's ``/<vehicle>/<node>``)."""
        alive = set()
        for name, namespace in self._node.get_node_names_and_namespaces():
            alive.add(name)
            alive.add(f'{namespace.rstrip("/")}/{name}')
        return [p for p in self.settings.participants if p not in alive]

    # -- each step ---------------------------------------------------------------------------
    def wait_for_command(self, stamp_ns: int, arrived: Callable[[], bool],
                         resend: Callable[[], None]) -> bool:
        """Wait up to ``command_timeout_s`` for ``arrived()`` (the motor command of
        ``stamp_ns``); ``resend()`` the instant's odometry every ``resend_after_s``, and
        check every ``liveness_check_s`` that every participant is still in the graph: one
        missing from every check for ``absent_for_s`` is gone (``runtime.liveness``: a
        live node starved past its DDS lease is missing for a moment, then back)."""
        s = self.settings
        self.watch_clock()
        check = min(s.liveness_check_s, s.resend_after_s)
        absence = AbsenceWatch(s.absent_for_s)
        resend_ns = int(s.resend_after_s * NS_PER_S)
        last_sent = time.monotonic_ns()
        deadline = time.monotonic() + s.command_timeout_s
        while not self._spinner.spin_until(arrived, min(check, max(0.0, deadline - time.monotonic()))):
            if not running() or time.monotonic() >= deadline:
                return arrived()
            gone = absence.gone(self.absent_nodes(), time.monotonic())
            if gone:
                self._stats['command_timeouts'] += 1
                raise NodeFailure(f'no motor command for t = {seconds(stamp_ns):.3f} s: node(s) '
                                  f'gone from the graph for {absence.absent_for_s:g} s: '
                                  f'{", ".join(gone)}')
            self.watch_clock()
            if time.monotonic_ns() - last_sent >= resend_ns:
                resend()
                self._stats['odometry_resent'] += 1
                last_sent = time.monotonic_ns()
        return True

    def command_missing(self, stamp_ns: int, rejections, vehicles: list[str] | None = None) -> None:
        """No command within the timeout: stop the run (``on_timeout: error``) naming who
        left the graph (and, in a fleet, the ``vehicles`` whose command is missing), or
        hold the last command and warn."""
        self._stats['command_timeouts'] += 1
        absent = self.absent_nodes()
        who = (f'node(s) gone from the graph: {", ".join(absent)}' if absent
               else 'every participant is still in the graph')
        timeout = self.settings.command_timeout_s
        of = f' of {", ".join(vehicles)}' if vehicles else ''
        message = (f'no motor command{of} for t = {seconds(stamp_ns):.3f} s within {timeout:g} s; '
                   f'{who}')
        if self.settings.on_timeout == 'error':
            raise NodeFailure(message)
        rejections('timeout', message + '; holding the last command')

    def _recorder_within_window(self, stamp_ns: int) -> bool:
        """Spin until the recorder is at most ``recorder_window_s`` behind ``stamp_ns``
        (True; at once without a recorder), or ``command_timeout_s`` or a stop (False)."""
        s = self.settings
        return not s.recorder or self._spinner.spin_until(
            lambda: stamp_ns - self.recorder_stamp_ns <= s.recorder_window_ns,
            s.command_timeout_s)

    def keep_recorder_within_window(self, stamp_ns: int) -> None:
        """Each step: the recorder within the window (NodeFailure after the timeout)."""
        if self._recorder_within_window(stamp_ns) or not running():
            return
        s = self.settings
        raise NodeFailure(f'{s.recorder} fell {seconds(stamp_ns - self.recorder_stamp_ns):.2f} s '
                          f'behind (window {s.recorder_window_ns / NS_PER_S:g} s) for '
                          f'{s.command_timeout_s:g} s')

    def wait_for_recorder_to_catch_up(self, last_ns: int) -> None:
        """At the end: the recorder within the window of the last sample."""
        if self._recorder_within_window(last_ns) or not running():
            return
        s = self.settings
        raise NodeFailure(f'{s.recorder} did not catch up with the last sample (t = '
                          f'{seconds(last_ns):.3f} s) within {s.command_timeout_s:g} s')
