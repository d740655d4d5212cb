"""``range_relay``: the radio of the simulated world.

A robot's broadcast travels in two rounds each control period, and the relay
delivers both to robot i only while the TRUE distance (from the dynamics nodes'
odometry, not from what the robots claim; ``odometry_topic`` names another, as an
external plant's ``formation/odom`` from its robot side) is within i's
communication radius:

1. its state: the robot's odometry, bundled with the others i hears into one
   ``radio/neighbour_states`` message (``formation_interfaces/NeighbourStates``, one
   ``RobotState`` per neighbour heard, ascending id; ``t_s`` is the instant the odometry held for on the
   trial's time, :mod:`formation_common.trial_time`: in realtime each robot's stamps
   are read through where its clock stands against the relay's, and the relay relays
   nothing until it has heard the trial's start instant);
2. what its controller then broadcasts on ``radio/broadcast`` (state, reference and
   the law's terms, ``formation_interfaces/Broadcast``), bundled into one
   ``radio/neighbour_broadcasts`` message (``NeighbourBroadcasts``).

Each link (j -> i) may lose messages (probability, seeded) and delay them (whole
periods in lockstep, seconds in realtime). Whether a link is up is decided once per
period and holds for both rounds, so a robot always gets a neighbour's state and
broadcast of the same period. In lockstep a round goes out once every robot's
part of that round has arrived; in realtime a timer sends the latest each period.
Broadcasts are forwarded as they came, once their values are finite and their
sender is the robot whose topic they came on. In lockstep a message stamped for a
period after the round the relay is collecting is refused (a robot's next one
comes only once the relay has sent the round before it), so a stranger cannot fill
rounds ahead.
"""

import math
import sys
import time
from collections import defaultdict, deque

from nav_msgs.msg import Odometry

from formation_common import names
from formation_common.executor import run_node
from formation_common.health import PeriodLateness
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import (
    NAMESPACE_FORMAT, ODOMETRY_TOPIC, Param, ParameterError, declare, odometry_topic, robot_names)
from formation_common.qos import EXCHANGE_QOS, input_qos
from formation_common.stamps import StampWindow
from formation_common.trial_time import ClockOffset
from formation_common import codecs
from formation_network.radio import RadioError, RadioLinks

STATES, BROADCASTS = 0, 1


class RangeRelayNode(ProjectNode):
    """Lifecycle node that filters broadcasts by true distance.

    Broadcasts are forwarded as they came; states are relayed from the odometry.
    """

    def __init__(self, **kwargs):
        super().__init__(names.RELAY_NODE, **kwargs)
        self._timer = None

    def parameters(self):
        return [
            NAMESPACE_FORMAT,
            ODOMETRY_TOPIC,
            Param('robot_ids', [0], 'ids of every robot of the trial'),
            Param('comm_radii_m', [1.0], 'communication radius Rc of each robot [m]', low=0.0,
                  positive=True),
            Param('delay_s', 0.0, 'delay of every link [s] (lockstep: rounded to whole periods)',
                  low=0.0),
            Param('loss_probability', 0.0, 'probability that a link drops a period', low=0.0,
                  high=1.0),
            Param('seed', 0, 'seed of the loss draws', low=0),
            Param('links.from_ids', [-1], 'per-link overrides: sender ids ([-1]: none)'),
            Param('links.to_ids', [-1], 'per-link overrides: receiver ids'),
            Param('links.delay_s', [0.0], 'per-link overrides: delay [s]', low=0.0),
            Param('links.loss_probability', [0.0], 'per-link overrides: loss probability',
                  low=0.0, high=1.0),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        self._robots = robot_names(p)
        self._odometry = odometry_topic(p)
        ids = [int(i) for i in p['robot_ids']]
        if len(set(ids)) != len(ids) or len(ids) != len(p['comm_radii_m']):
            raise ParameterError('robot_ids must be distinct, one per entry of comm_radii_m')
        overrides = {}
        if list(p['links.from_ids']) != [-1]:
            columns = [p[f'links.{k}'] for k in ('from_ids', 'to_ids', 'delay_s', 'loss_probability')]
            if len({len(c) for c in columns}) != 1:
                raise ParameterError('links.* must all have the same length')
            overrides = {(int(j), int(i)): (d, q) for j, i, d, q in zip(*columns)}
        try:
            self._links = RadioLinks(dict(zip(ids, p['comm_radii_m'])), p['delay_s'],
                                     p['loss_probability'], p['seed'], overrides,
                                     self.period if self.mode == 'lockstep' else None)
        except RadioError as err:
            raise ParameterError(str(err)) from None
        self._ids = sorted(ids)
        # Per round, what is relayed of each robot: a state row (t, id, x, y, phi,
        # v, w) or a Broadcast. Lockstep: period -> {id: item}. Realtime: the items
        # heard, newest last, per sender, for delayed delivery.
        self._records = [defaultdict(dict), defaultdict(dict)]
        self._pack = [codecs.neighbour_states_msg, codecs.neighbour_broadcasts_msg]
        self._next = [0, 0]
        self._history = [{rid: deque() for rid in ids}, {rid: deque() for rid in ids}]
        self._out = [{}, {}]
        self.follow_trial_start()
        self._clocks = {}
        self._stamps = StampWindow()
        for rid in self._ids:
            self.subscribe(Odometry, self._robots.topic(rid, self._odometry),
                           lambda msg, rid=rid: self._on_odom(rid, msg),
                           input_qos(self.mode, 'sensor'), sole=True)
            self.subscribe(codecs.message_type(names.BROADCAST),
                           self._robots.topic(rid, names.BROADCAST),
                           lambda msg, rid=rid: self._on_broadcast(rid, msg),
                           input_qos(self.mode, 'stream'), sole=True)
            for n, topic in ((STATES, names.NEIGHBOUR_STATES),
                             (BROADCASTS, names.NEIGHBOUR_BROADCASTS)):
                self._out[n][rid] = self.publisher(codecs.message_type(topic),
                                                   self._robots.topic(rid, topic), EXCHANGE_QOS)

    def activate(self):
        if self.mode == 'realtime':
            self.lateness = PeriodLateness(self.period, 'relay')
            self._timer = self.create_timer(self.period, self._send_latest)

    def deactivate(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None

    def _on_odom(self, rid, msg):
        if msg.header.frame_id != codecs.WORLD_FRAME:
            self.reject(self._robots.topic(rid, self._odometry),
                        f'odometry in frame {msg.header.frame_id[:40]!r}, not '
                        f'{codecs.WORLD_FRAME!r}')
            return
        t, x, y, yaw, v, w = codecs.planar_state(msg)
        if not all(math.isfinite(value) for value in (t, x, y, yaw, v, w)):
            self.reject(self._robots.topic(rid, self._odometry), f'non-finite state ({x}, {y}, {yaw}, {v}, {w})')
            return
        if self.mode == 'realtime':
            t = self._trial_time(rid, t)
            if t is None:
                return
        row = (t, rid, x, y, yaw, v, w)
        self._heard(STATES, rid, t, row, self._robots.topic(rid, self._odometry))

    def _trial_time(self, rid, stamp):
        """Realtime: the trial time of robot ``rid``'s odometry stamped ``stamp`` [s, its
        clock], read through where that clock stands against this node's (a robot's
        clock may be off); None if the stamp is refused, or before the trial's start
        instant is heard (no trial to relay yet)."""
        now_ns = self.get_clock().now().nanoseconds
        # Held to its source's last first: a stamp far off would set the clock off.
        refused = self._stamps.admit({rid: stamp}, now_ns * 1e-9, in_order=False)
        if refused:
            self.reject(self._robots.topic(rid, self._odometry), refused)
            return None
        clock = self._clocks.setdefault(rid, ClockOffset())
        clock.hear(now_ns, stamp)
        return self.trial_start.trial_time(clock.local(stamp))

    def _on_broadcast(self, rid, msg):
        topic = self._robots.topic(rid, names.BROADCAST)
        try:
            t, sender = codecs.broadcast_row(msg)[:2]
        except codecs.MessageError as err:
            self.reject(topic, str(err))
            return
        if sender != rid:
            self.reject(topic, f'a broadcast of robot {sender} on the topic of robot {rid}')
            return
        self._heard(BROADCASTS, rid, t, msg, topic)

    def _heard(self, n, rid, t, item, topic):
        if self.mode == 'lockstep':
            k = self.period_index(t)
            if k > self._next[n]:
                self.reject(topic, f'stamp t = {t:.3f} s is for a round after the one '
                                   f'being collected (t = {self._next[n] * self.period:.3f} s)')
                return
            # The first of a robot's period is kept: a later, different one (a second
            # publisher's; which is whose cannot be told) is refused, as it may come
            # after the round went out, or before a delayed link delivers it.
            kept = self._records[n][k].setdefault(rid, item)
            if kept is not item:
                if kept != item:
                    self.reject(topic, f'a second, different message for t = {t:.3f} s '
                                       '(the first is kept)')
                return
            self._send_lockstep()
        else:
            self._history[n][rid].append((self._now(), item))

    def _send_lockstep(self):
        if not self._out[STATES][self._ids[0]].is_activated:
            return
        full = len(self._ids)
        for n in (STATES, BROADCASTS):
            while len(self._records[n].get(self._next[n], ())) == full:
                k = self._next[n]
                if n == STATES:
                    self._links.decide(k, {rid: row[2:4] for rid, row in self._records[n][k].items()})
                stamp = self.stamp_of(k * self.period)
                for rid in self._ids:
                    items = [self._records[n][k_sent][j] for j, k_sent in self._links.deliveries(rid, k)]
                    self._out[n][rid].publish(self._pack[n](items, stamp))
                self._next[n] = k + 1
        self._forget()

    def _forget(self):
        # Records stay until both rounds have gone out and no delayed link needs them.
        keep_from = min(self._next) - self._links.max_delay_periods - 1
        for store in self._records:
            for old in [k for k in store if k < keep_from]:
                del store[old]
        self._links.forget_before(keep_from)

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _send_latest(self):
        self.lateness.ran(time.monotonic())
        positions = {rid: queue[-1][1][2:4] for rid, queue in self._history[STATES].items() if queue}
        if len(positions) < len(self._ids):
            return
        now = self._now()
        stamp = self.get_clock().now().to_msg()
        heard = self._links.heard_now(positions)
        for n in (STATES, BROADCASTS):
            # No round is sent before its first message is heard (the broadcasts
            # come once the controllers run).
            if not any(self._history[n].values()):
                continue
            for rid in self._ids:
                items = [item for item in (self._delivered(n, j, rid, now) for j in heard[rid])
                         if item is not None]
                self._out[n][rid].publish(self._pack[n](items, stamp))

    def _delivered(self, n, j, i, now):
        """The newest item of ``j`` old enough to have crossed link ``j -> i``."""
        queue = self._history[n][j]
        # A second beyond the longest delay is all any link can still need.
        while len(queue) > 1 and queue[1][0] <= now - self._links.max_delay_s - 1.0:
            queue.popleft()
        cutoff = now - self._links.delay_s(j, i)
        for received, item in reversed(queue):
            if received <= cutoff:
                return item
        return None


def main(args=None):
    """Entry point of ``ros2 run formation_network range_relay``."""
    return run_node(RangeRelayNode, args)


if __name__ == '__main__':
    sys.exit(main())
