"""ROS plumbing shared by the nodes of all three packages.

It lives here because the reference generator is the package the other two depend
on: declared parameters with descriptors, the QoS profiles of the project's topics,
the base lifecycle node, and the two time modes.
"""

import faulthandler
import math
import os
import signal
import sys
from collections import Counter
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

MODES = ('lockstep', 'realtime')

#: Every topic that takes part in the lockstep exchange: nothing may be lost, a
#: receiver that is briefly behind must still get every period, and one whose
#: subscription matched a moment after the first message (discovery at start-up)
#: still gets it (transient local): otherwise the exchange waits forever. /clock
#: uses it too; rclpy's own time source subscribes volatile, which it also serves.
EXCHANGE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ParameterError(ValueError):
    """A parameter value that a node refuses at configuration."""


@dataclass(frozen=True)
class Param:
    """A parameter to declare: name, default (its type is the parameter's type), meaning.

    ``low``/``high`` become the descriptor's inclusive range (numbers and number
    arrays are checked element by element at configuration); ``positive`` refuses
    zero as well; ``read_only`` marks structure that must not change while running;
    ``finite=False`` lets NaN stand for "not set".
    """

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    positive: bool = False
    read_only: bool = True
    length: int | None = None
    finite: bool = True


def declare(node, params):
    """Declare ``params`` on ``node`` and return ``{name: value}``, checked.

    Raises
    ------
    ParameterError
        Naming the parameter, for a value out of range, of the wrong length, or
        not finite.
    """
    values = {}
    for spec in params:
        descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        if spec.low is not None or spec.high is not None:
            scalar = spec.default[0] if isinstance(spec.default, list) and spec.default else spec.default
            if isinstance(scalar, int) and not isinstance(scalar, bool):
                descriptor.integer_range = [IntegerRange(
                    from_value=int(spec.low if spec.low is not None else -2**62),
                    to_value=int(spec.high if spec.high is not None else 2**62), step=0)]
            else:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=float(spec.low if spec.low is not None else -1e300),
                    to_value=float(spec.high if spec.high is not None else 1e300), step=0.0)]
        value = node.declare_parameter(spec.name, spec.default, descriptor).value
        values[spec.name] = _check(spec, value)
        if not spec.read_only and isinstance(node, ProjectNode):
            node.tunable[spec.name] = spec
    return values


def _check(spec, value):
    items = list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else None
    if items is not None and spec.length is not None and len(items) != spec.length:
        raise ParameterError(f'{spec.name} must have {spec.length} entries, got {len(items)}')
    for item in (items if items is not None else [value]):
        if spec.finite and isinstance(item, float) and not math.isfinite(item):
            raise ParameterError(f'{spec.name} must be finite, got {item}')
        if isinstance(item, (int, float)) and not isinstance(item, bool):
            if spec.low is not None and item < spec.low or spec.high is not None and item > spec.high:
                raise ParameterError(
                    f'{spec.name} = {item} is outside [{spec.low}, {spec.high}]')
            if spec.positive and not item > 0:
                raise ParameterError(f'{spec.name} must be > 0, got {item}')
    return items if items is not None else value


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
        self._diagnostics = self.publisher(DiagnosticArray, '/diagnostics', EXCHANGE_QOS)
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
                _check(spec, param.value)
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
            if common['mode'] not in MODES:
                raise ParameterError(f"mode must be one of {MODES}, got {common['mode']!r}")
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
        """Called by :func:`run_node` when told to stop, before the node is destroyed
        (default: nothing); ``executor`` still spins the node."""

    def period_index(self, t):
        """The control period whose start is trial time ``t`` [s]."""
        return round(t / self.period)


#: Both run every callback on the one spinning thread. ``events`` (rclpy's
#: EventsExecutor) queues ready entities in C++; ``single_threaded`` rebuilds a wait
#: set in Python on every wake-up, which costs about twice the CPU per message here:
#: enough that four robots at 50 Hz in realtime saturate two cores and diverge.
EXECUTORS = {'events': EventsExecutor, 'single_threaded': SingleThreadedExecutor}


def make_executor():
    """The executor named by ``FORMATION_EXECUTOR`` (default ``events``).

    Raises
    ------
    ValueError
        For a name not in :data:`EXECUTORS`.
    """
    name = os.environ.get('FORMATION_EXECUTOR', 'events')
    if name not in EXECUTORS:
        raise ValueError(f'FORMATION_EXECUTOR must be one of {sorted(EXECUTORS)}, got {name!r}')
    return EXECUTORS[name]()


def init_with_stop_flag(args=None):
    """``rclpy.init(args)`` without rclpy's signal handlers; returns a list that
    SIGINT and SIGTERM append to, for the caller's loop to check.

    rclpy's own handler would shut the context down under a callback that is
    taking a message, and an asynchronous KeyboardInterrupt can land in a callback
    the executor runs from C++ (it once left the trial runner hanging). SIGUSR1
    prints every thread's Python stack to stderr at once, even while the process
    is stuck in C (the trial runner asks for it before it kills a process that does
    not stop, or that stopped answering).
    """
    stop = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    return stop


def start_at_once(prog):
    """A ``start`` for :func:`run_nodes` in standalone use, with no lifecycle manager:
    each node is configured and activated at once; one that cannot be configured
    ends the process with status 2 and a line naming ``prog``."""
    def start(node):
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            print(f'{prog}: could not start (see the log line above)', file=sys.stderr)
            return 2
        node.trigger_activate()
        return 0
    return start


def run_node(node_class, args=None, start=None):
    """Spin one node of ``node_class`` until told to stop: :func:`run_nodes` of one."""
    return run_nodes(lambda: [node_class()], args, start)


def run_nodes(make_nodes, args=None, start=None):
    """Spin the nodes ``make_nodes()`` returns on one single-threaded executor until
    told to stop.

    The entry point of every executable: SIGINT or SIGTERM ends it with status 0
    (:func:`init_with_stop_flag`: the signals only raise a flag that the spin loop
    checks; SIGUSR1 prints the Python stacks).
    ``make_nodes`` runs after ``rclpy.init(args)``, so every node it creates takes
    its parameters from the same ``--ros-args`` (a params file keyed by fully
    qualified names serves nodes in different namespaces alike). ``start``, if
    given, is called with each new node before they spin; a non-zero status it
    returns ends the process at once with that status.
    """
    stop = init_with_stop_flag(args)
    nodes = []
    executor = None
    status = 0
    try:
        nodes = make_nodes()
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        for node in nodes:
            status = start(node) if start is not None else 0
            if status:
                break
        while not status and not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        if not status:
            for node in nodes:
                node.before_stop(executor)
    except ExternalShutdownException:
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
