"""The lifecycle base of every node of the project."""

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from formation_common import names
from formation_common.parameters import Param, ParameterError, check, declare
from formation_common.qos import EXCHANGE_QOS
from formation_common.sources import SourceWatch, endpoint


def quiet_subscription(node, msg_type, topic, callback, qos, raw=False):
    """A subscription without rclpy's default QoS-event handlers.

    Those handlers are waitables that the single-threaded executor walks in Python
    on every wake-up; on the project's fixed, matching QoS they never fire, and
    leaving them out makes each wake-up markedly cheaper. ``raw``: the callback
    gets the serialized message (bytes).
    """
    return node.create_subscription(
        msg_type, topic, callback, qos, raw=raw,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))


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
        if self._node.count_publishers(topic) <= 1:
            return False
        self.state.crowded.add(topic)
        found = self.state.judge(topic, [
            endpoint(info.node_name, info.node_namespace, info.endpoint_gid)
            for info in self._node.get_publishers_info_by_topic(topic)], final)
        if found is not None:
            self._report(found)
        return True


class ProjectNode(LifecycleNode):
    """A lifecycle node of the project: ``mode`` and ``control_period_s`` declared,
    configuration refused (back to unconfigured) with one clear log line.

    Subclasses implement :meth:`configure` (declare the rest, build everything)
    and may override :meth:`activate`; both return nothing or raise. A message a
    node refuses goes through :meth:`reject`: counted per topic, logged (throttled)
    and reported on ``/diagnostics``. A topic subscribed with ``sole=True`` must
    have one publisher (:class:`SourceGuard`, :attr:`sources`): a second one is
    logged once per stranger, reported on ``/diagnostics`` (value
    ``second publisher <topic>`` naming the strangers; level ERROR for a motor
    command, else WARN), and handed to :meth:`second_publisher`.

    Parameters declared ``read_only=False`` may be set while the node runs: a value
    that breaks its :class:`Param` rule is refused with the reason (rclpy itself
    refuses read-only ones, wrong types and values outside the descriptor's range),
    and an accepted one reaches :meth:`parameters_changed`.

    A ``change_state`` request for a transition the current state does not offer
    (``ros2 lifecycle set X configure`` twice) is answered ``success: false`` with a
    warning; rclpy's own service raises there, which ends the process.
    """

    def subscribe(self, msg_type, topic, callback, qos, raw=False, sole=False):
        """:func:`quiet_subscription` on this node; ``sole``: ``topic`` must have one
        publisher, the one :func:`formation_common.sources.expected_publisher` names."""
        subscription = quiet_subscription(self, msg_type, topic, callback, qos, raw)
        if sole:
            self.sources.add(topic)
        return subscription

    def publisher(self, msg_type, topic, qos):
        """A lifecycle publisher without default QoS-event handlers (see :meth:`subscribe`)."""
        return self.create_lifecycle_publisher(
            msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))

    def __init__(self, name, **kwargs):
        super().__init__(name, **kwargs)
        self.mode = None
        self.period = None
        self.rejected = Counter()
        self.second_publishers = {}
        self.sources = SourceGuard(self, self._second_publisher)
        self.tunable = {}
        self._diagnostics = self.publisher(DiagnosticArray, names.DIAGNOSTICS.name, EXCHANGE_QOS)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._parameters_set)
        self._change_state = self._service_change_state.callback
        self._service_change_state.callback = self._change_state_if_offered

    def _change_state_if_offered(self, request, response):
        offered = {t[0] for t in self._state_machine.available_transitions}
        # A request by label is checked by rclpy itself.
        if request.transition.label or request.transition.id in offered:
            return self._change_state(request, response)
        self.get_logger().warning(
            f'change_state refused: transition {request.transition.id} is not offered in '
            f'state {self._state_machine.current_state[1]!r}')
        response.success = False
        return response

    def _validate_parameters(self, params):
        for param in params:
            spec = self.tunable.get(param.name)
            if spec is None:
                continue
            try:
                check(spec, param.value)
            except ParameterError as err:
                self.get_logger().warning(f'set {param.name} refused: {err}')
                return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _parameters_set(self, params):
        values = {p.name: p.value for p in params if p.name in self.tunable}
        if values:
            self.get_logger().info(f'parameters set: {values}')
            self.parameters_changed(values)

    def reject(self, topic, reason):
        """Refuse one message received on ``topic``: count it, log it, report it."""
        self.rejected[topic] += 1
        self.get_logger().error(f'{topic}: message refused ({self.rejected[topic]} so far): {reason}',
                                throttle_duration_sec=1.0)
        self._publish_diagnostics()

    def _second_publisher(self, found):
        self.second_publishers[found.topic] = found
        self.get_logger().error(f'{found.text()}; {self.second_publisher(found)}')
        self._publish_diagnostics()

    def second_publisher(self, found):
        """What the node does about the :class:`~formation_common.sources.
        SecondPublisher` ``found``, said in the log line that reports it (default:
        it filters by content, as every input is)."""
        if self.mode == 'lockstep':
            return ('which message came from whom cannot be told: each period keeps the '
                    'first valid message, a later different one is refused and counted')
        return ('which message came from whom cannot be told: valid messages are taken '
                'in order, and the stranger\'s may be among them')

    def _publish_diagnostics(self):
        found = self.second_publishers.values()
        level = DiagnosticStatus.OK
        if self.rejected or found:
            level = DiagnosticStatus.WARN
        if any(f.source.motor for f in found):
            level = DiagnosticStatus.ERROR
        message = (f'{sum(self.rejected.values())} messages refused' if self.rejected
                   else 'no message refused')
        if found:
            message += '; second publisher on ' + ', '.join(sorted(f.topic for f in found))
        status = DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=message,
            values=[KeyValue(key=f'rejected {topic}', value=str(count))
                    for topic, count in sorted(self.rejected.items())]
            + [KeyValue(key=key, value=value)
               for key, value in sorted(f.diagnostic() for f in found)])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)

    def on_configure(self, state):
        try:
            common = declare(self, [
                Param('mode', 'lockstep', "time mode: 'lockstep' (sim time, /clock) or 'realtime'"),
                Param('control_period_s', 0.01, 'control period [s]', low=0.0, positive=True),
            ])
            if common['mode'] not in names.MODES:
                raise ParameterError(f"mode must be one of {names.MODES}, got {common['mode']!r}")
            self.mode = common['mode']
            self.period = common['control_period_s']
            self.configure()
        except (ParameterError, ParameterException, ValueError) as err:
            # The node stays unconfigured; its parameters stay declared, so it is
            # restarted with corrected values rather than configured again.
            self.get_logger().error(f'configuration refused: {err}')
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        self.activate()
        result = super().on_activate(state)
        self._publish_diagnostics()
        return result

    def on_deactivate(self, state):
        self.deactivate()
        return super().on_deactivate(state)

    def configure(self):
        """Declare parameters and create the node's interfaces."""
        raise NotImplementedError

    def activate(self):
        """Start the node's work (default: nothing beyond the lifecycle publishers)."""

    def deactivate(self):
        """Stop the node's work (default: nothing beyond the lifecycle publishers)."""

    def parameters_changed(self, values):
        """Apply ``{name: value}`` of tunable parameters just set (default: nothing)."""

    def before_stop(self, executor):
        """Called by :func:`formation_common.executor.run_node` when told to stop, before the node is destroyed
        (default: nothing); ``executor`` still spins the node."""

    def period_index(self, t):
        """The control period whose start is trial time ``t`` [s]."""
        return round(t / self.period)
