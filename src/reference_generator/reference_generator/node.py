"""``reference_generator``: broadcasts the common reference trajectory on ``/reference``.

Each message is one record of :data:`formation_common.codecs.REFERENCE_FIELDS`:
q_od, its derivatives up to jerk, phi_od, u_od and their first two derivatives at
trial time ``t``. Lockstep: one sample per ``/clock`` tick, at ``t = k * period``
computed from the period index. Realtime: a timer samples at ``now - start``, trial
time starting when the node is first activated; deactivated, it pauses the trial's
reference, and activated again it goes on from the instant it paused at (the start
instant shifts by the pause), so a controller sees a reference that went stale for
the pause, never one that went back.

The node owns the trial's time (:mod:`formation_common.trial_time`): it publishes the
start instant on ``/trial/start_time`` (``builtin_interfaces/Time``, ROS time;
transient local) when activated, and in realtime again every second while active
(a volatile subscription hears it within a second of joining) and at once when it
resumes from a pause, shifted. In lockstep the instant is 0, the start of ``/clock``.
"""

import math
import sys
import time

from builtin_interfaces.msg import Time
from rclpy.time import Time as RosTime
from rosgraph_msgs.msg import Clock

from formation_common import codecs, names
from formation_common.executor import run_node
from formation_common.health import PeriodLateness
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import Param, ParameterError, declare
from formation_common.qos import EXCHANGE_QOS, LATCHED_QOS
from reference_generator.trajectories import CONFIG_KEYS, TrajectoryError, from_config

_VECTOR_KEYS = {'center_m', 'start_m', 'velocity_mps'}
#: Every trajectory parameter of every type.
_KEYS = sorted({key for kind_keys in CONFIG_KEYS.values() for key in kind_keys})
_UNSET = math.nan
#: Realtime: seconds between two publications of the trial's start instant.
START_REPEAT_S = 1.0


class ReferenceGeneratorNode(ProjectNode):
    """Lifecycle node sampling one :class:`reference_generator.trajectories.Trajectory`."""

    def __init__(self, **kwargs):
        super().__init__(names.REFERENCE_GENERATOR_NODE, **kwargs)
        # Not ``_timers``: that is rclpy Node's own list, which the executor spins;
        # replacing it dropped ProjectNode's status timer, so the node's matched inputs
        # were said only at transitions and the runner waited on a stale report.
        self._realtime_timers = []

    def parameters(self):
        return [
            Param('trajectory.type', 'circle', f'one of {sorted(CONFIG_KEYS)}'),
            Param('publish_period_s', 0.0,
                  'realtime: period of the samples [s]; 0 = the control period', low=0.0),
            *(Param(f'trajectory.{key}', [_UNSET, _UNSET] if key in _VECTOR_KEYS else _UNSET,
                    f'trajectory parameter {key} (only those of the chosen type are set)',
                    finite=False)
              for key in _KEYS),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        self._start_ns = None
        self._paused_ns = None
        self._next_k = 0
        self._last_tick = None
        kind = p['trajectory.type']
        config = {'type': kind}
        for key in _KEYS:
            value = self.get_parameter(f'trajectory.{key}').value
            is_set = not all(math.isnan(v) for v in (value if key in _VECTOR_KEYS else [value]))
            if is_set:
                config[key] = list(value) if key in _VECTOR_KEYS else value
        try:
            self._trajectory = from_config(config)
        except TrajectoryError as err:
            raise ParameterError(str(err)) from None
        self._publish_period = p['publish_period_s'] or self.period
        self._pub = self.publisher(codecs.message_type(names.REFERENCE), names.REFERENCE.name,
                                   EXCHANGE_QOS)
        self._pub_start = self.publisher(Time, names.TRIAL_START.name, LATCHED_QOS)
        if self.mode == 'lockstep':
            self.subscribe(Clock, names.CLOCK.name, self._on_clock, EXCHANGE_QOS, sole=True)
        self.get_logger().info(f'reference: {self._trajectory}')

    def activate(self):
        if self.mode == 'realtime':
            now = self.get_clock().now().nanoseconds
            if self._start_ns is None:
                self._start_ns = now
            else:
                # Resumed: the trial's time goes on from where it paused.
                self._start_ns += now - self._paused_ns
                self.get_logger().info(
                    f'resumed at t = {(now - self._start_ns) * 1e-9:.3f} s after a pause of '
                    f'{(now - self._paused_ns) * 1e-9:.3f} s')
            self.lateness = PeriodLateness(self._publish_period, 'reference')
            self._realtime_timers = [self.create_timer(self._publish_period, self._on_timer),
                                     self.create_timer(START_REPEAT_S, self._publish_start)]
        else:
            self._start_ns = 0
        self._publish_start()

    def deactivate(self):
        if self._realtime_timers:
            for timer in self._realtime_timers:
                self.destroy_timer(timer)
            self._realtime_timers = []
            self._paused_ns = self.get_clock().now().nanoseconds

    def _publish_start(self):
        self._pub_start.publish(RosTime(nanoseconds=self._start_ns).to_msg())

    def status_values(self):
        if self.mode == 'lockstep':
            return [('next period', str(self._next_k))]
        t = (None if self._start_ns is None else
             ((self._paused_ns if not self.active else self.get_clock().now().nanoseconds)
              - self._start_ns) * 1e-9)
        return [('trial time [s]', 'not started' if t is None else f'{t:.3f}')]

    def _on_clock(self, msg):
        if not self._pub.is_activated:
            return
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        k = self.period_index(t)
        # The clock owner advances one period at a time: the first tick of each
        # period is sampled, and a tick that is not the next period's (a second
        # publisher's) is refused rather than sampled again or ahead.
        if k != self._next_k:
            if (k, t) != self._last_tick:
                self.reject(names.CLOCK.name, f'tick t = {t:.3f} s, but the next period is '
                                              f't = {self._next_k * self.period:.3f} s')
            return
        self._next_k = k + 1
        self._last_tick = (k, t)
        self._pub.publish(codecs.reference_to_msg(self._trajectory.sample(k * self.period)))

    def _on_timer(self):
        self.lateness.ran(time.monotonic())
        now = self.get_clock().now()
        t = (now.nanoseconds - self._start_ns) * 1e-9
        self._pub.publish(codecs.reference_to_msg(self._trajectory.sample(t), now.to_msg()))


def main(args=None):
    """Entry point of ``ros2 run reference_generator reference_generator``."""
    return run_node(ReferenceGeneratorNode, args)


if __name__ == '__main__':
    sys.exit(main())
