"""``lockstep_clock``: the owner of ``/clock`` in a lockstep trial.

It publishes t = 0 when activated, then t_{k+1} = (k + 1) * control_period_s as soon
as every robot's dynamics node has published its state of period k + 1, that is,
once every robot has integrated period k under the command of period k. The trial's
time thus advances exactly as fast as its slowest participant, whatever the load.
After ``n_periods`` it stops.
"""

import sys
from collections import defaultdict

from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from reference_generator.node_support import EXCHANGE_QOS, Param, ProjectNode, declare, run_node
from robot_sim_node import conversions


class LockstepClockNode(ProjectNode):
    """Lifecycle node publishing ``/clock`` one control period at a time."""

    def __init__(self, **kwargs):
        super().__init__('lockstep_clock', **kwargs)
        self._k = 0
        self._seen = defaultdict(set)

    def configure(self):
        p = declare(self, [
            Param('robot_ids', [0], 'ids of every robot whose state the clock waits for'),
            Param('n_periods', 1, 'periods after which the clock stops', low=1),
        ])
        self._ids = {int(i) for i in p['robot_ids']}
        self._n_periods = p['n_periods']
        self._clock_pub = self.publisher(Clock, '/clock', EXCHANGE_QOS)
        for rid in sorted(self._ids):
            self.subscribe(Odometry, f'/robot_{rid}/odom',
                                     lambda msg, rid=rid: self._on_odom(rid, msg), EXCHANGE_QOS)

    def on_activate(self, state):
        result = super().on_activate(state)
        self._publish(0)
        return result

    def _on_odom(self, rid, msg):
        k = self.period_index(conversions.seconds(msg.header.stamp))
        if k <= self._k:
            return
        self._seen[k].add(rid)
        if k == self._k + 1 and self._seen[k] >= self._ids and self._k < self._n_periods:
            del self._seen[k]
            self._k = k
            self._publish(k)

    def _publish(self, k):
        msg = Clock()
        msg.clock = conversions.stamp(k * self.period)
        self._clock_pub.publish(msg)


def main(args=None):
    """Entry point of ``ros2 run robot_sim_node lockstep_clock``."""
    return run_node(LockstepClockNode, args)


if __name__ == '__main__':
    sys.exit(main())
