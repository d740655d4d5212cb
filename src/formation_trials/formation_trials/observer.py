"""What the trial runner hears of a trial: :class:`TrialObserver`.

The runner's view of the trial is held to the same checks as the nodes': an
odometry message in another frame than the world frame, or with a value that is not
finite, is refused; so is a message of the project with a value that is not finite;
and in lockstep the first
valid value of each period is kept, so a second publisher on a topic cannot replace
what the trial's own node sent (:class:`formation_trials.periods.PeriodLog`).

It also looks at who publishes each topic the trial needs one publisher on
(:func:`formation_trials.trial_plan.expected_endpoints`; every second of wall time,
:class:`formation_common.source_guard.SourceGuard`): a second publisher is said once,
naming the topic and the stranger, and kept for ``provenance.json``; one on a robot's
command topic makes the trial unsafe (:attr:`TrialObserver.unsafe`): that robot's
dynamics node brakes, and the runner ends the trial. The dynamics node looks before
every command it applies, and every node that takes a topic looks at its publishers too,
so they can see a stranger that comes and goes between two of the runner's looks:
what they report on ``/diagnostics`` is taken as if the runner had seen it
(:meth:`TrialObserver.take_reports`), and one on a command topic makes the trial
unsafe.

A stamp far ahead of the trial is refused too: the runner keeps :attr:`now_s` at the
first period it has not completed (lockstep) or at the time since it began to
activate the nodes (realtime, so no node's own trial time is ahead of it); in
lockstep a message may be :data:`AHEAD_PERIODS` periods ahead of that (each topic's
queue holds 100, the trial waits for the slowest of its nodes, not for the runner),
in realtime :data:`formation_common.stamps.AHEAD_LIMIT_S`. What is refused is said
once per topic and counted, and ``samples.csv`` and ``metrics.json`` hold only what
was taken.
"""

import math
import time
from collections import Counter

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry

from formation_common import names
from formation_common.health import LATENESS_KEY, PHYSICS_TICK
from formation_common.lifecycle import quiet_subscription
from formation_common.source_guard import SourceGuard
from formation_common.qos import DIAGNOSTICS_QOS, EXCHANGE_QOS, LATCHED_QOS
from formation_common.sources import reported
from formation_common.stamps import AHEAD_LIMIT_S
from formation_common.trial_time import TrialStart, nanoseconds
from formation_common.codecs import (
    WORLD_FRAME, MessageError, internals_from_msg, loop_internals_from_msg, message_type,
    planar_state, reference_from_msg)
from formation_trials.periods import PeriodLog
from formation_trials.realtime_watch import RateBound, RealTimeWatch, SilentRobots
from formation_trials.trial_plan import expected_endpoints

#: Realtime, how far past the trial's end the nodes' stamps may run (they publish
#: until they are stopped, after the reference generator).
REALTIME_OVERRUN_S = 2.0


#: Lockstep: how many periods past the first incomplete one a message may be stamped
#: for: the depth of a topic's queue here, and the two periods by which the trial's
#: exchange can run ahead of a message still queued.
AHEAD_PERIODS = EXCHANGE_QOS.depth + 2


class TrialObserver(PeriodLog):
    """What the runner hears of the trial, kept per control period (the bag is
    :class:`formation_trials.recorder.TrialRecorderNode`'s).

    Attributes
    ----------
    refused : collections.Counter
        Messages refused, by topic.
    second_publishers : dict
        ``{topic: [stranger, ...]}`` of the topics seen with a second publisher.
    unsafe : formation_common.sources.SecondPublisher or None
        The first second publisher seen on a robot's command topic.
    """

    def __init__(self, node, scenario, say, mode='lockstep', plants='sim', rate_bound=RateBound()):
        super().__init__(scenario, first_valid=mode == 'lockstep',
                         overrun_s=REALTIME_OVERRUN_S if mode == 'realtime' else 0.0)
        #: Messages handled so far, of every topic it follows.
        self.heard = 0
        #: ``{node: {what: seconds}}``: the largest lateness each node said of itself.
        self.node_lateness = {}
        self._say = say
        self.refused = Counter()
        self.second_publishers = {}
        self.unsafe = None
        self._node = node
        self._start = TrialStart(0 if mode == 'lockstep' else None)
        self._sources = SourceGuard(node, self._second_publisher)
        for topic, _, _ in expected_endpoints(scenario, mode, plants=plants):
            self._sources.add(topic)
        # An external plant's through its robot side, at the control rate.
        self._odometry = names.formation_odometry(plants)
        self.ahead_s = AHEAD_PERIODS * self.period if mode == 'lockstep' else AHEAD_LIMIT_S
        for rid in self.ids:
            quiet_subscription(node, Odometry, self.scenario.robot_names.topic(rid, self._odometry),
                               lambda msg, rid=rid: self._on_odom(rid, msg), EXCHANGE_QOS)
            quiet_subscription(node, message_type(names.INTERNALS),
                               self.scenario.robot_names.topic(rid, names.INTERNALS),
                               lambda msg, rid=rid: self._on_internals(rid, msg), EXCHANGE_QOS)
            if self.at_robot:
                quiet_subscription(node, message_type(names.LOOP_INTERNALS),
                                   self.scenario.robot_names.topic(rid, names.LOOP_INTERNALS),
                                   lambda msg, rid=rid: self._on_loop(rid, msg), EXCHANGE_QOS)
        quiet_subscription(node, message_type(names.REFERENCE), names.REFERENCE.name,
                           self._on_reference,
                           EXCHANGE_QOS)
        quiet_subscription(node, DiagnosticArray, names.DIAGNOSTICS.name, self.take_reports,
                           DIAGNOSTICS_QOS)
        #: Realtime: whether the trial keeps real time, and which robots fell silent
        #: (None in lockstep).
        self.watch = self.silent = None
        if mode == 'realtime':
            self.silent = SilentRobots(say)
            node.create_timer(0.1, lambda: self.silent.check(time.monotonic()))
            quiet_subscription(node, Time, names.TRIAL_START.name, self._on_start, LATCHED_QOS)
            robots = scenario.robot_names
            plant = names.ROBOT_SIDE_NODE if plants == 'external' else names.SIM_NODE
            self.watch = RealTimeWatch(
                self.period, {rid: robots.node(rid, names.CONTROLLER_NODE) for rid in self.ids},
                {rid: robots.node(rid, plant) for rid in self.ids}, rate_bound)

    def trial_now(self):
        """Realtime: the trial's time now [s] by the runner's clock; before the
        trial's start instant was heard, :attr:`now_s` (the time since the runner
        began to activate the nodes, which is ahead of it)."""
        now = self._start.trial_time(self._node.get_clock().now().nanoseconds)
        return self.now_s if now is None else now

    def timing(self, wall_s):
        """The achieved rates (:meth:`PeriodLog.timing`), and realtime the lateness and
        the rate bound's verdict (:meth:`RealTimeWatch.timing`)."""
        out = super().timing(wall_s)
        if self.watch is not None:
            out.update(self.watch.timing())
            out['node_lateness_s'] = dict(sorted(self.node_lateness.items()))
            out['odometry_silences_s'] = {str(rid): gaps for rid, gaps
                                          in sorted(self.silent.silences.items())}
        return out

    def starved(self, wall_s, ran, dead=()):
        """Realtime: why the trial could not keep real time (what the watch said while
        it ran; else, if it ``ran`` (not failed, not interrupted), the whole trial's
        control rates over ``wall_s`` against the bound, said here, but for the
        controllers named in ``dead``, whose process died), or None."""
        if self.watch is None:
            return None
        line = None if not ran else self.watch.whole_trial(
            {rid: self.control_steps[rid] / max(wall_s, 1e-9) for rid in self.ids
             if self.watch.controllers[rid] not in dead})
        if line is not None:
            self._say(f'STARVED: {line}')
        return self.watch.starved

    def last_look(self):
        """Look at every topic's publishers once more (the trial is over)."""
        self._sources.check(final=True)

    def take_reports(self, msg):
        """Take the second publishers that the nodes report in the DiagnosticArray
        ``msg``, as if the runner had seen them itself (a stranger that publishes for
        less than a second of wall time may come and go between two of its looks)."""
        for status in msg.status:
            for value in status.values:
                if value.key.endswith(LATENESS_KEY):
                    self._node_lateness(status.name, value)
                    continue
                found = reported(value.key, value.value)
                if found is not None and found.topic not in self.second_publishers:
                    self._second_publisher(found)

    def _node_lateness(self, fqn, value):
        """A node's own largest lateness on its status (:class:`PeriodLateness`)."""
        try:
            seconds = float(value.value)
        except ValueError:
            return
        if math.isfinite(seconds):
            what = value.key[:-len(LATENESS_KEY)].strip()
            self.node_lateness.setdefault(fqn[:200], {})[what[:40]] = seconds
            if what == PHYSICS_TICK and self.watch is not None:
                self.watch.physics_late(fqn[:200], seconds)

    def _second_publisher(self, found):
        self.second_publishers[found.topic] = list(found.strangers)
        if found.source.motor and self.unsafe is None:
            self.unsafe = found
            self._say(f'UNSAFE: {found.text()}: the robot\'s dynamics node brakes, and the '
                      'trial is ended')
        elif not found.source.motor:
            rule = ' and the first-valid rule' if self.first_valid else ''
            self._say(f'{found.text()}: which message came from whom cannot be told; what '
                      f'is recorded is what the checks{rule} kept')

    def _refuse(self, topic, reason):
        self.refused[topic] += 1
        if self.refused[topic] == 1:
            self._say(f'{topic} refused (said once; counted in provenance.json): {reason}')

    def _on_odom(self, rid, msg):
        self.heard += 1
        topic = self.scenario.robot_names.topic(rid, self._odometry)
        if msg.header.frame_id != WORLD_FRAME:
            self._refuse(topic, f'frame {msg.header.frame_id[:40]!r}, not {WORLD_FRAME!r}')
            return
        _, *state = planar_state(msg)
        # The header is the dynamics node's ROS clock: on the trial's time from its
        # start instant (none heard yet: no trial to file it in).
        t = self._start.trial_time(nanoseconds(msg.header.stamp))
        if t is None or self.before_start(t):
            return
        refused = self.add_odom(rid, t, tuple(state))
        if refused:
            self._refuse(topic, refused)
        elif self.watch is not None:
            self.watch.state(rid, t)
            self.silent.heard(rid, time.monotonic())

    def _on_internals(self, rid, msg):
        self.heard += 1
        topic = self.scenario.robot_names.topic(rid, names.INTERNALS)
        try:
            record = internals_from_msg(msg)
        except MessageError as err:
            # Not recorded: the period then stays incomplete, and the stall report
            # names this topic.
            self._refuse(topic, str(err))
            return
        refused = self.add_internals(rid, record)
        if refused:
            self._refuse(topic, refused)
        elif self.watch is not None:
            self.watch.law(rid, record['t'])

    def _on_loop(self, rid, msg):
        self.heard += 1
        topic = self.scenario.robot_names.topic(rid, names.LOOP_INTERNALS)
        try:
            record = loop_internals_from_msg(msg)
        except MessageError as err:
            self._refuse(topic, str(err))
            return
        if self.before_start(record['t']):
            return
        refused = self.add_loop_internals(rid, record)
        if refused:
            self._refuse(topic, refused)

    def _on_start(self, msg):
        refused = self._start.hear(nanoseconds(msg),
                                   self._node.get_clock().now().nanoseconds)
        if refused:
            self._refuse(names.TRIAL_START.name, refused)

    def _on_reference(self, msg):
        self.heard += 1
        try:
            ref = reference_from_msg(msg)
        except MessageError as err:
            self._refuse(names.REFERENCE.name, str(err))
            return
        refused = self.add_reference(ref)
        if refused:
            self._refuse(names.REFERENCE.name, refused)
