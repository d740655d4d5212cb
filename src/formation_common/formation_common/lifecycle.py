"""The lifecycle base of every node of the project."""

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from formation_common import names
from formation_common.parameters import Param, ParameterError, check, declare
from formation_common.qos import EXCHANGE_QOS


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


class ProjectNode(LifecycleNode):
    """A lifecycle node of the project: ``mode`` and ``control_period_s`` declared,
    configuration refused (back to unconfigured) with one clear log line.

    Subclasses implement :meth:`configure` (declare the rest, build everything)
    and may override :meth:`activate`; both return nothing or raise. A message a
    node refuses goes through :meth:`reject`: counted per topic, logged (throttled)
    and reported on ``/diagnostics``.

    Parameters declared ``read_only=False`` may be set while the node runs: a value
    that breaks its :class:`Param` rule is refused with the reason (rclpy itself
    refuses read-only ones, wrong types and values outside the descriptor's range),
    and an accepted one reaches :meth:`parameters_changed`.

    A ``change_state`` request for a transition the current state does not offer
    (``ros2 lifecycle set X configure`` twice) is answered ``success: false`` with a
    warning; rclpy's own service raises there, which ends the process.
    """

    def subscribe(self, msg_type, topic, callback, qos, raw=False):
        """:func:`quiet_subscription` on this node."""
        return quiet_subscription(self, msg_type, topic, callback, qos, raw)

    def publisher(self, msg_type, topic, qos):
        """A lifecycle publisher without default QoS-event handlers (see :meth:`subscribe`)."""
        return self.create_lifecycle_publisher(
            msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))

    def __init__(self, name, **kwargs):
        super().__init__(name, **kwargs)
        self.mode = None
        self.period = None
        self.rejected = Counter()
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

    def _publish_diagnostics(self):
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if self.rejected else DiagnosticStatus.OK,
            name=self.get_fully_qualified_name(),
            message=(f'{sum(self.rejected.values())} messages refused' if self.rejected
                     else 'no message refused'),
            values=[KeyValue(key=f'rejected {topic}', value=str(count))
                    for topic, count in sorted(self.rejected.items())])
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
