"""Who publishes a node's inputs of one trusted source: :class:`SourceGuard`, the ROS
side of :mod:`formation_common.sources` (which decides, free of ROS)."""

from rclpy.clock import Clock, ClockType

from formation_common.sources import SourceWatch, endpoint


class SourceGuard:
    """Looks, on a node's behalf, at who publishes each topic it takes from one
    trusted source (:mod:`formation_common.sources`), and reports a second publisher.

    Every ``period_s`` of wall time (a timer of its own on the steady clock: a
    lockstep trial's ``/clock`` may stall, and a look must not wait for it) it reads
    each watched topic's publishers from the ROS graph
    (``get_publishers_info_by_topic``) and calls ``report`` with each
    :class:`~formation_common.sources.SecondPublisher` that is news (once per
    stranger). :meth:`look` looks at one topic at once: a motor command's, before
    each command is applied (a count of its publishers, cheap, unless it has more
    than one).

    Parameters
    ----------
    node : rclpy.node.Node
    report : callable
        Called with a :class:`~formation_common.sources.SecondPublisher`.
    period_s : float
    """

    def __init__(self, node, report, period_s=1.0):
        self._node = node
        self._report = report
        self._period_s = period_s
        self.state = SourceWatch()
        self._timer = None

    def add(self, topic, source=None):
        """Take ``topic`` (resolved like a subscription's name) from one publisher:
        ``source`` (default: :func:`formation_common.sources.expected_publisher`)."""
        self.state.watch(self._node.resolve_topic_name(topic), source)
        if self._timer is None:
            self._timer = self._node.create_timer(
                self._period_s, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def check(self, final=False):
        """Look at every watched topic now; ``final``: report strangers whose node is
        not known yet without waiting for it (the last look)."""
        for topic in list(self.state.sources):
            self._look(topic, final)

    def look(self, topic):
        """Look at the watched ``topic`` now; whether it has more than one publisher
        (it then stays in ``state.crowded``)."""
        return self._look(self._node.resolve_topic_name(topic))

    def _look(self, topic, final=False):
        """Whether ``topic`` has more than one publisher; report what is news."""
        # A count costs a tenth of the endpoints' details (measured: about 5 us of CPU
        # against 50-60 us for a topic of two publishers), which only a crowded topic
        # needs.
        count = self._node.count_publishers(topic)
        if count == 1 and self.state.needs_incumbent(topic):
            # A publisher of any name (a driver's odometry): the first seen alone.
            for info in self._node.get_publishers_info_by_topic(topic):
                self.state.seen_alone(topic, endpoint(info.node_name, info.node_namespace,
                                                      info.endpoint_gid))
        if count <= 1:
            return False
        self.state.crowded.add(topic)
        found = self.state.judge(topic, [
            endpoint(info.node_name, info.node_namespace, info.endpoint_gid)
            for info in self._node.get_publishers_info_by_topic(topic)], final)
        if found is not None:
            self._report(found)
        return True
