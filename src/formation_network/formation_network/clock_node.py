"""``lockstep_clock``: the owner of ``/clock`` in a lockstep trial.

It publishes t = 0 when activated, then t_{k+1} = (k + 1) * control_period_s as soon
as every robot's dynamics node has published its state of period k + 1, that is,
once every robot has integrated period k under the command of period k. The trial's
time thus advances exactly as fast as its slowest participant, whatever the load.
After ``n_periods`` it stops. Deactivated, it pauses the trial: it keeps taking the
states of the period under way but publishes nothing; activated again, it goes on
from that period (t = 0 only on the first activation after configure), so a paused
trial's result is the unpaused one's.

A watchdog on the steady (wall) clock notices a period that has not completed for
``stall_timeout_s``: a process that stopped answering. It then asks every node of
the trial for what it last published (the exchange topics are transient local, so a
new subscription receives each live writer's recent history) and, once every node's
history has come (at least ``_ASK_S``) or after ``_ASK_MAX_S``, ends the trial:
``/clock`` stops, and one error line and an ERROR status on ``/diagnostics`` name the
silent node, that is, the one whose history did not come (a stopped or dead process
serves none), or else the first node in the chain of period k that has not published
its part.
"""

import math
import sys
import time
from collections import defaultdict

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RclClock, ClockType
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from formation_common import names
from formation_common.executor import run_node
from formation_common.lifecycle import ProjectNode, quiet_subscription
from formation_common.parameters import NAMESPACE_FORMAT, Param, declare, robot_names
from formation_common.qos import EXCHANGE_QOS
from formation_common import codecs

#: What a controller may command its robot with (one of them, per its output and
#: where its torque loop runs): the robot's period is done once one is in.
COMMANDS = (names.CMD_WHEEL_TORQUE, names.LOOP_COMMAND, names.CMD_VEL)

#: How long [s] the watchdog listens for the nodes' histories at least, and at most:
#: a stopped process never serves one, and on a busy machine the live ones' took more
#: than 2 s to be discovered (a CI run named every dynamics node silent).
_ASK_S = 2.0
_ASK_MAX_S = 10.0


class LockstepClockNode(ProjectNode):
    """Lifecycle node publishing ``/clock`` one control period at a time."""

    def __init__(self, **kwargs):
        super().__init__(names.CLOCK_NODE, **kwargs)
        self._watchdog = None

    def parameters(self):
        return [
            NAMESPACE_FORMAT,
            Param('robot_ids', [0], 'ids of every robot whose state the clock waits for'),
            Param('n_periods', 1, 'periods after which the clock stops', low=1),
            Param('stall_timeout_s', 10.0,
                  'wall seconds without a complete period before the trial is ended', low=0.0,
                  positive=True, read_only=False),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        self._robots = robot_names(p)
        self._k = None
        self._seen = defaultdict(dict)    # period -> {robot id: its first state}
        self._progress_ns = None
        self._asking = None
        self._stalled = False
        self._ids = {int(i) for i in p['robot_ids']}
        self._n_periods = p['n_periods']
        self._stall_ns = p['stall_timeout_s'] * 1e9
        self._clock_pub = self.publisher(Clock, names.CLOCK.name, EXCHANGE_QOS)
        for rid in sorted(self._ids):
            # Kept while paused (inactive): the states of the period under way
            # complete it, and the clock goes on from there once activated.
            self.subscribe(Odometry, self._robots.topic(rid, names.ODOM),
                           lambda msg, rid=rid: self._on_odom(rid, msg), EXCHANGE_QOS, sole=True,
                           inactive=True)

    def parameters_changed(self, values):
        if 'stall_timeout_s' in values:
            self._stall_ns = values['stall_timeout_s'] * 1e9

    def activate(self):
        self._watchdog = self.create_timer(0.5, self._check_progress,
                                           clock=RclClock(clock_type=ClockType.STEADY_TIME))
        if self._k is None:
            self._k = 0
            self._publish(0)
        else:
            # Resumed: the pause is no stall.
            self._progress_ns = time.monotonic_ns()
            self._advance()

    def status_values(self):
        return [('period', 'not started' if self._k is None else str(self._k)),
                ('stall timeout [s]', f'{self._stall_ns * 1e-9:g}')]

    def deactivate(self):
        if self._watchdog is not None:
            self.destroy_timer(self._watchdog)
            self._watchdog = None

    def _on_odom(self, rid, msg):
        if msg.header.frame_id != codecs.WORLD_FRAME:
            self.reject(self._robots.topic(rid, names.ODOM),
                        f'odometry in frame {msg.header.frame_id[:40]!r}, not '
                        f'{codecs.WORLD_FRAME!r}')
            return
        t, *state = codecs.planar_state(msg)
        if not all(math.isfinite(value) for value in (t, *state)):
            # Not a state of the trial (a stranger's, or broken): it must not count
            # towards completing a period.
            self.reject(self._robots.topic(rid, names.ODOM), f'non-finite state {state}')
            return
        k = self.period_index(t)
        if k < (self._k or 0) or self._stalled:
            return
        # The first state of a robot's period counts; a later, different one (a
        # second publisher's) is refused, also once the period is complete.
        kept = self._seen[k].setdefault(rid, state)
        if kept != state:
            self.reject(self._robots.topic(rid, names.ODOM),
                        f'a second, different state for t = {k * self.period:.3f} s '
                        '(the first is kept)')
            return
        if self.active:
            self._advance()

    def _advance(self):
        """Publish the next period once every robot's state of it has come."""
        k = self._k + 1
        if self._seen[k].keys() >= self._ids and self._k < self._n_periods:
            self._seen.pop(self._k, None)
            self._k = k
            self._publish(k)

    def _publish(self, k):
        msg = Clock()
        msg.clock = codecs.stamp(k * self.period)
        self._clock_pub.publish(msg)
        self._progress_ns = time.monotonic_ns()

    # The watchdog.

    def _check_progress(self):
        if self._stalled or self._k >= self._n_periods:
            return
        now = time.monotonic_ns()
        if self._asking is None:
            if now - self._progress_ns > self._stall_ns:
                self._asking = (now, _Histories(self, sorted(self._ids), self._robots))
        else:
            asked_s = (now - self._asking[0]) * 1e-9
            if asked_s > _ASK_MAX_S or (asked_s > _ASK_S and not self._asking[1].silent()):
                self._end_stalled(self._asking[1])

    def _end_stalled(self, histories):
        self._stalled = True
        t = self._k * self.period
        waiting = sorted(self._ids - set(self._seen.get(self._k + 1, {})))
        behind = histories.behind(t, waiting)
        # Nodes that have not published yet serve no history either: of the silent,
        # those the chain of the period points at are the suspects.
        silent = histories.silent()
        culprits = [fqn for fqn in silent if any(fqn in text for text in behind)] or silent
        text = (f'lockstep stalled at t = {t:.3f} s: no state of period {self._k + 1} from '
                f'robot(s) {waiting} for {self._stall_ns * 1e-9:g} s; first node behind: '
                f'{", ".join(behind)}'
                + (f'; silent (published nothing when asked): {", ".join(culprits)}'
                   if culprits else '')
                + '; the trial is ended')
        self.get_logger().error(text)
        histories.close()
        msg = DiagnosticArray(status=[DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name=self.get_fully_qualified_name(), message=text,
            values=[KeyValue(key=names.STALL_AT_KEY, value=f'{t:.6f}'),
                    KeyValue(key=names.STALL_SILENT_KEY, value=','.join(culprits)),
                    KeyValue(key=names.STALL_BEHIND_KEY, value='; '.join(behind))])])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)


class _Histories:
    """What each node of the trial last published, heard by late subscriptions."""

    def __init__(self, node, ids, robots):
        self._node = node
        self._ids = ids
        self._robots = robots
        self.latest = {}          # topic -> latest stamp [s], or -1.0 for any message
        self._subs = []
        typed = codecs.message_type
        self._listen(typed(names.REFERENCE), names.REFERENCE.name, self._trial_time)
        for rid in ids:
            self._listen(Odometry, self._robots.topic(rid, names.ODOM), self._header_time)
            self._listen(typed(names.BROADCAST), self._robots.topic(rid, names.BROADCAST),
                         lambda msg: msg.state.t_s)
            self._listen(JointState, self._robots.topic(rid, names.CMD_WHEEL_TORQUE),
                         self._header_time)
            self._listen(typed(names.LOOP_COMMAND), self._robots.topic(rid, names.LOOP_COMMAND),
                         self._trial_time)
            self._listen(TwistStamped, self._robots.topic(rid, names.CMD_VEL), self._header_time)
            for topic in (names.NEIGHBOUR_STATES, names.NEIGHBOUR_BROADCASTS):
                self._listen(typed(topic), self._robots.topic(rid, topic), self._any)

    def _listen(self, msg_type, topic, stamp_of):
        def heard(msg):
            self.latest[topic] = max(self.latest.get(topic, -1.0), stamp_of(msg))
        self._subs.append(quiet_subscription(self._node, msg_type, topic, heard, EXCHANGE_QOS))

    @staticmethod
    def _header_time(msg):
        return codecs.seconds(msg.header.stamp)

    @staticmethod
    def _trial_time(msg):
        return msg.t_s

    @staticmethod
    def _any(msg):
        return -1.0

    def _outputs(self):
        """``{node fqn: [its output topics]}``."""
        out = {'/' + names.REFERENCE_GENERATOR_NODE: [names.REFERENCE.name],
               '/' + names.RELAY_NODE: [self._robots.topic(r, topic) for r in self._ids
                                        for topic in (names.NEIGHBOUR_STATES,
                                                      names.NEIGHBOUR_BROADCASTS)]}
        for rid in self._ids:
            out[self._robots.node(rid, names.SIM_NODE)] = [self._robots.topic(rid, names.ODOM)]
            out[self._robots.node(rid, names.CONTROLLER_NODE)] = [
                self._robots.topic(rid, names.BROADCAST),
                *(self._robots.topic(rid, topic) for topic in COMMANDS)]
        return out

    def silent(self):
        """Nodes none of whose outputs delivered anything."""
        return [fqn for fqn, topics in self._outputs().items()
                if not any(topic in self.latest for topic in topics)]

    def behind(self, t, waiting):
        """For the robots ``waiting`` at period time ``t``: the first node of the
        period's chain (dynamics state, reference, controller phase 1, relay,
        controller phase 2, dynamics) whose output for ``t`` is missing."""
        out = [self._robots.node(rid, names.SIM_NODE) for rid in self._ids
               if self.latest.get(self._robots.topic(rid, names.ODOM), -1.0) < t - 1e-9]
        if out:
            return out
        for rid in waiting:
            ns = self._robots.namespace(rid)
            if self.latest.get(names.REFERENCE.name, -1.0) < t - 1e-9:
                culprit = '/' + names.REFERENCE_GENERATOR_NODE
            elif max(self.latest.get(self._robots.topic(rid, topic), -1.0)
                     for topic in COMMANDS) >= t - 1e-9:
                culprit = self._robots.node(rid, names.SIM_NODE)
            elif self.latest.get(self._robots.topic(rid, names.BROADCAST), -1.0) >= t - 1e-9:
                culprit = f'/{names.RELAY_NODE} or a neighbour of {ns} (its broadcasts of round 2)'
            else:
                culprit = (f'{self._robots.node(rid, names.CONTROLLER_NODE)} or '
                           f'/{names.RELAY_NODE} (round 1)')
            if culprit not in out:
                out.append(culprit)
        return out

    def close(self):
        for sub in self._subs:
            self._node.destroy_subscription(sub)


def main(args=None):
    """Entry point of ``ros2 run formation_network lockstep_clock``."""
    return run_node(LockstepClockNode, args)


if __name__ == '__main__':
    sys.exit(main())
