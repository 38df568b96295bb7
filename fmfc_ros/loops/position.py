"""The position loop: what happens around the position law at each odometry sample and at
each control instant of the clock (the position_controller node and the engine call it).

- The reference in force: every trajectory and set-point message goes into a
  ``ReferenceQueue`` (RotorS's queueing by ``time_from_start``; later references replace
  earlier ones from their first point on). Before any reference has arrived the vehicle
  idles if it is on the ground (level, heading held, no thrust: "rotors idle until the
  first reference") and holds where the first odometry put it if it is airborne (a
  controller restarted in flight).
- Refused input (non-finite, a non-unit quaternion): the safe command (level, heading
  and thrust held), counted.
- A stale odometry stream (none for ``failsafe.stale_after_s`` of sim time), judged at
  each control instant of the clock (``tick``): the descent failsafe
  (``fmfc_ros.control.failsafe``). When odometry returns, the failsafe commands that
  instant and the controller resumes bumplessly from its thrust at the next one, whichever
  of the clock tick and the odometry came first.
- A controller swap (``controller_type`` or any gain at run time) takes effect at the next
  odometry sample, starting from the old controller's applied inputs (bumpless).
"""
from __future__ import annotations

from typing import Any, Mapping

from fmfc_ros.control.factory import make_position_controller
from fmfc_ros.control.failsafe import FAILSAFE_INTERNALS, FAILSAFE_SPECS, DescentFailsafe, FailsafeConfig
from fmfc_ros.control.position import InvalidInputError, PositionController, estimate_from_odometry
from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.loops.events import EventLog
from fmfc_ros.model.reference_queue import ReferenceQueue
from fmfc_ros.model.rotation import yaw_quaternion
from fmfc_ros.model.samples import AttitudeThrustCommand, OdometrySample, ReferenceSample
from fmfc_ros.params.spec import Spec, read_params

REFERENCE_STREAM_SPEC = Spec('reference_stream', 'bool', 'a trajectory generator is part of the '
                             'graph: wait for it at start and for the reference of every stamp '
                             '(false: use whatever reference is in force, e.g. command/pose)')
WAIT_FOR_REFERENCE_SPEC = Spec(
    'wait_for_reference', 'bool', 'start handshake: t = 0 waits until this controller has '
    'received a reference (set point or trajectory); for a source that publishes before the '
    'run starts, since a volatile reader hears only what is sent after its writer matched it')
POSITION_LOOP_SPECS = (REFERENCE_STREAM_SPEC, WAIT_FOR_REFERENCE_SPEC) + FAILSAFE_SPECS


class PositionLoop:
    """One position controller and its supervision; see the module docstring."""

    def __init__(self, params: Mapping[str, Any], where: str) -> None:
        self.where = where
        values = read_params(POSITION_LOOP_SPECS, params, where, allow_unknown=True)
        self.period_ns = control_period_ns(params, where)
        self.reference_stream = values['reference_stream']
        self.wait_for_reference = values['wait_for_reference']
        self.controller: PositionController = make_position_controller(
            params, where, period_ns=self.period_ns)
        self.failsafe = DescentFailsafe(self._failsafe_config(params))
        self.queue = ReferenceQueue()
        self.events = EventLog()
        self._hold_reference: ReferenceSample | None = None
        self._last_odometry_ns: int | None = None
        self._last_height_m: float | None = None
        #: The last instant the failsafe commanded (the controller skips it).
        self._failsafe_stamp_ns = -1
        self._next_controller: PositionController | None = None

    def _failsafe_config(self, params: Mapping[str, Any]) -> FailsafeConfig:
        loop = self.controller.loop
        return FailsafeConfig.from_params(params, self.where, loop.gravity_m_s2, loop.max_thrust_n,
                                          loop.contact_height_m, loop.ground_idle_margin_m)

    # -- inputs --------------------------------------------------------------------------
    def references(self, samples: list[ReferenceSample]) -> None:
        """Queue the points of one trajectory or set-point message."""
        self.queue.push(samples)

    def start_ready(self) -> bool:
        """The loop's own condition for t = 0 (``wait_for_reference``)."""
        return not self.wait_for_reference or self.queue.last_stamp_ns is not None

    def reference_ready(self, stamp_ns: int) -> bool:
        """The reference for ``stamp_ns`` is final (always, without a reference stream)."""
        return not self.reference_stream or self.queue.covers(stamp_ns)

    def reconfigure(self, params: Mapping[str, Any]) -> None:
        """Run-time parameters: a new controller from the next step (bumpless), the
        failsafe's new settings at once. Raises ParameterError/ValueError, changing
        nothing, if ``params`` do not make a controller."""
        controller = make_position_controller(params, self.where, period_ns=self.period_ns)
        config = FailsafeConfig.from_params(
            params, self.where, controller.loop.gravity_m_s2, controller.loop.max_thrust_n,
            controller.loop.contact_height_m, controller.loop.ground_idle_margin_m)
        self._next_controller = controller
        self.failsafe.config = config

    def swap_to(self, params: Mapping[str, Any], controller_type: str) -> None:
        """Switch to ``controller_type`` at the next step (the engine's timed swaps)."""
        self._next_controller = make_position_controller(params, self.where, controller_type,
                                                         period_ns=self.period_ns)

    # -- the steps -----------------------------------------------------------------------
    def step(self, odom: OdometrySample, overdue: bool = False) -> AttitudeThrustCommand | None:
        """The command for this odometry sample, or None when the failsafe already
        commanded its instant. ``overdue``: its reference did not come in time (the last
        one in force is used)."""
        if self.failsafe.engaged:
            try:
                estimate_from_odometry(odom)
            except InvalidInputError as exc:
                self.events.refuse(f'input refused: {exc}; the failsafe keeps flying', 'input')
                return None
            command = self.failsafe.command(odom.stamp_ns)
            self.failsafe.release()
            self.controller.resume_from(command)
            self._last_odometry_ns = odom.stamp_ns
            self._last_height_m = odom.position_m[2]
            self.events.info(f'odometry back at t = {odom.stamp_ns / 1e9:.3f} s: failsafe off, '
                             f'{self.controller.name} resumes at the next instant')
            if odom.stamp_ns > self._failsafe_stamp_ns:
                self._failsafe_stamp_ns = odom.stamp_ns
                return command
            return None
        if odom.stamp_ns <= self._failsafe_stamp_ns:
            return None   # the failsafe commanded this instant; the controller takes the next
        if overdue:
            self.events.warning(f'no reference for t = {odom.stamp_ns / 1e9:.3f} s in time: '
                                'using the last one', 'reference-late')
        if self._next_controller is not None:
            self._next_controller.start_from(self.controller)
            self.controller, self._next_controller = self._next_controller, None
            self.events.info(f'switched to controller {self.controller.name}')
        reference = self.queue.at(odom.stamp_ns)
        try:
            if reference is None:
                command = self._without_reference(odom)
            else:
                command = self.controller.update(odom, reference)
        except InvalidInputError as exc:
            self.events.refuse(f'input refused: {exc}; sending the safe command', 'input')
            return self.controller.safe_command(odom.stamp_ns)
        # Only valid odometry counts as fresh: a stream of NaNs goes stale too.
        self._last_odometry_ns = odom.stamp_ns
        self._last_height_m = odom.position_m[2]
        self.failsafe.observe(command)
        return command

    def _without_reference(self, odom: OdometrySample) -> AttitudeThrustCommand:
        """Before any reference: idle on the ground, else hold the first airborne position."""
        est = estimate_from_odometry(odom)
        loop = self.controller.loop
        if self._hold_reference is None:
            if est.position_m[2] < loop.contact_height_m + loop.ground_idle_margin_m:
                return self.controller.idle_command(odom.stamp_ns, est.yaw_rad)
            zero = (0.0, 0.0, 0.0)
            self._hold_reference = ReferenceSample(odom.stamp_ns, odom.position_m,
                                                   yaw_quaternion(est.yaw_rad), zero, zero, zero, zero)
            self.events.info('no reference yet: holding the first airborne odometry position')
        return self.controller.update(odom, self._hold_reference)

    def tick(self, now_ns: int) -> AttitudeThrustCommand | None:
        """At a control instant of the clock: the failsafe's command while odometry is
        stale (None otherwise, and for an instant already commanded)."""
        now = now_ns // self.period_ns * self.period_ns
        if not self.failsafe.is_stale(self._last_odometry_ns, now) or now <= self._failsafe_stamp_ns:
            return None
        if not self.failsafe.engaged:
            never = self.controller.last_command is None
            self.failsafe.engage(now, self._last_height_m)
            self.events.error(
                f'odometry stale: none since t = {self._last_odometry_ns / 1e9:.3f} s '
                f'(failsafe.stale_after_s = {self.failsafe.config.stale_after_ns / 1e9:g} s); '
                f'failsafe: level, descending at {self.failsafe.config.descent_rate_m_s:g} m/s '
                f'from the hover thrust {self.failsafe.hover_thrust_n:.2f} N'
                + (' (no command sent yet: rotors stay stopped)' if never else ''))
        self._failsafe_stamp_ns = now
        return self.failsafe.command(now)

    # -- what it reports ------------------------------------------------------------------
    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of ``state_values`` (position_controller/state), fixed per controller."""
        return self.controller.internal_names + FAILSAFE_INTERNALS

    def state_values(self) -> dict[str, float]:
        return {**self.controller.internals(), **self.failsafe.internals()}
