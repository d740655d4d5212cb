"""The lifecycle base of every node of the project: :class:`ProjectNode`."""

import copy
import time
from collections import Counter

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.lifecycle import LifecycleNode, LifecyclePublisher, TransitionCallbackReturn
from rclpy.qos import QoSCompatibility, qos_check_compatible
from rclpy.qos_overriding_options import QoSOverridingOptions
from rcl_interfaces.msg import SetParametersResult

from formation_common import codecs, names
from formation_common.health import InputHealth
from formation_common.parameters import Param, ParameterError, check, declare
from formation_common.qos import DIAGNOSTICS_QOS, input_qos
from formation_common.source_guard import SourceGuard
from formation_common.trial_time import TrialStart, nanoseconds

#: The parameters every node of the project has.
COMMON_PARAMETERS = (
    Param('mode', 'lockstep', "time mode: 'lockstep' (sim time, /clock) or 'realtime'"),
    Param('control_period_s', 0.01, 'control period [s]', low=0.0, positive=True),
)

#: Seconds between two of a node's statuses on ``/diagnostics`` (diagnostic_updater's
#: default rate), on the steady clock: a paused or stalled ``/clock`` must not stop them.
STATUS_PERIOD_S = 1.0


def quiet_subscription(node, msg_type, topic, callback, qos, raw=False, **kwargs):
    """A subscription without rclpy's default QoS-event handlers: waitables the
    executor walks on every wake-up, which never fire on the project's matching QoS (a
    project node looks for incompatible publishers itself, :meth:`ProjectNode.subscribe`).
    ``raw``: the callback gets bytes; ``kwargs`` go to ``create_subscription``."""
    return node.create_subscription(
        msg_type, topic, callback, qos, raw=raw,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False), **kwargs)


class ProjectNode(LifecycleNode):
    """A lifecycle node of the project, its whole lifecycle as ros2/demos'
    ``lifecycle_py`` has it.

    - **Construction** declares every parameter (:meth:`parameters`, with
      :data:`COMMON_PARAMETERS`), so ``ros2 param list`` shows them before
      configure; a value the descriptor refuses is kept and refused, with its
      reason, at configure. Parameters that depend on others (a robot loop's) are
      declared by :meth:`configure` and stay declared.
    - **configure** checks the values and creates the node's publishers,
      subscriptions and timers (:meth:`configure`); refused, everything it created
      is destroyed again and the node stays unconfigured (set a tunable value and
      configure again, or restart it).
    - **activate** / **deactivate**: the lifecycle publishers, then :meth:`activate`
      / :meth:`deactivate`. An inactive node ignores its inputs (a subscription made
      with :meth:`subscribe` passes nothing on unless ``inactive=True``) and
      publishes nothing but ``/diagnostics``.
    - **cleanup** destroys everything configure created (:meth:`cleanup` first), so
      a following configure builds the next trial from a clean state;
      **shutdown** does the same from any state.

    Every node says how it is on ``/diagnostics`` once a second, in every state,
    in diagnostic_updater's layout (one status: level, the node's name, a message,
    ``hardware_id`` the robot's namespace or the node's name, values): its lifecycle
    state, the rate and age of each input, refusals per topic, second publishers and
    what :meth:`status_values` adds (timeouts in force, estimates). A refusal or a
    second publisher is also reported at once.

    A message a node refuses goes through :meth:`reject`: counted per topic,
    logged (throttled) and reported. A topic subscribed with ``sole=True`` must
    have one publisher (:class:`SourceGuard`, :attr:`sources`): a second one is
    logged once per stranger, reported (value ``second publisher <topic>`` naming
    the strangers; level ERROR for a motor command, else WARN), and handed to
    :meth:`second_publisher`.

    Every subscription and publisher takes QoS overrides from parameters
    (rclpy's ``QoSOverridingOptions``: ``qos_overrides.<topic>.<kind>.<policy>``,
    history, depth and reliability, read at configure), and each status tick looks
    at every input's publishers: one whose QoS the subscription cannot match is
    named once in the log, with the policy (``qos_check_compatible``).

    Parameters declared ``read_only=False`` may be set while the node runs: a value
    that breaks its :class:`Param` rule is refused with the reason (rclpy itself
    refuses read-only ones, wrong types and values outside the descriptor's range),
    and an accepted one reaches :meth:`parameters_changed`.

    A ``change_state`` request for a transition the current state does not offer
    (``ros2 lifecycle set X configure`` twice) is answered ``success: false`` with a
    warning; rclpy's own service raises there, which ends the process.
    """

    def __init__(self, name, **kwargs):
        super().__init__(name, **kwargs)
        self.mode = None
        self.period = None
        self.active = False
        #: The primary state's label, as ``ros2 lifecycle get`` prints it.
        self.lifecycle_state = 'unconfigured'
        self.rejected = Counter()
        self.second_publishers = {}
        self.sources = SourceGuard(self, self._second_publisher)
        self.tunable = {}
        #: The trial's start instant, in a node that follows it (:meth:`follow_trial_start`).
        self.trial_start = None
        #: Configured: the entities the node had before configure (the rest is the trial's).
        self._owned = None
        self._health = InputHealth(time.monotonic())
        #: A node with periodic work measures it here (:class:`PeriodLateness`), and
        #: its status says the achieved rate and the largest lateness.
        self.lateness = None
        # Each input's subscription, and the publishers found incompatible (gids, and
        # how many per topic).
        self._inputs = {}
        self._incompatible = set()
        self._incompatible_on = Counter()
        self._publisher_counts = {}
        self._rates = []
        self._diagnostics = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS.name,
                                                  DIAGNOSTICS_QOS)
        declare(self, [*COMMON_PARAMETERS, *self.parameters()], check_values=False)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._parameters_set)
        guard_change_state(self, self._change_state_if_offered)
        self.create_timer(STATUS_PERIOD_S, self._status_tick,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    # What subclasses implement.

    def parameters(self):
        """The node's :class:`~formation_common.parameters.Param` list, declared at
        construction and read at configure (default: none beyond the common ones)."""
        return []

    def configure(self):
        """Read the parameters and create the node's interfaces."""
        raise NotImplementedError

    def activate(self):
        """Start the node's work (default: nothing beyond the lifecycle publishers)."""

    def deactivate(self):
        """Stop the node's work (default: nothing beyond the lifecycle publishers)."""

    def cleanup(self):
        """Let go of what is not a ROS entity (files, ...) before the entities that
        configure created are destroyed (default: nothing)."""

    def status_values(self):
        """``[(key, value), ...]`` the node adds to its status (default: none)."""
        return []

    def parameters_changed(self, values):
        """Apply ``{name: value}`` of tunable parameters just set (default: nothing)."""

    def before_stop(self, executor):
        """Called by :func:`formation_common.executor.run_node` when told to stop, before the node is destroyed
        (default: nothing); ``executor`` still spins the node."""

    # Interfaces.

    def subscribe(self, msg_type, topic, callback, qos, raw=False, sole=False, inactive=False):
        """:func:`quiet_subscription` on this node, QoS overridable by parameters;
        its messages are counted for the status. ``sole``: ``topic`` must have one
        publisher, the one :func:`formation_common.sources.expected_publisher` names.
        ``inactive``: messages reach ``callback`` in the inactive state too (else
        they are ignored until the node is active)."""
        name = self.resolve_topic_name(topic)
        health = self._health
        health.expect(name)

        def take(msg):
            health.heard(name, time.monotonic())
            if inactive or self.active:
                callback(msg)
        subscription = quiet_subscription(
            self, msg_type, topic, take, copy.copy(qos), raw,
            qos_overriding_options=QoSOverridingOptions.with_default_policies())
        self._inputs[name] = subscription
        if sole:
            self.sources.add(topic)
        return subscription

    def subscribe_bounded(self, topic, entries, callback, qos, sole=False):
        """Subscribe ``topic`` (a relayed array, :func:`formation_common.codecs.size_bound`)
        serialized, so that a message longer than ``entries`` entries take is refused
        (said, counted) before it is deserialized; ``callback`` gets the message."""
        def take(data):
            try:
                msg = codecs.bounded_message(data, topic, entries)
            except codecs.MessageError as err:
                self.reject(topic.name, str(err))
                return
            callback(msg)
        return self.subscribe(codecs.message_type(topic), topic.name, take, qos, raw=True,
                              sole=sole)

    def follow_trial_start(self):
        """Keep the trial's start instant in :attr:`trial_start` (configure calls this
        in a node that needs trial times, :mod:`formation_common.trial_time`): realtime
        from ``/trial/start_time`` (one source, heard inactive too), lockstep 0."""
        self.trial_start = TrialStart(0 if self.mode == 'lockstep' else None)
        if self.mode == 'realtime':
            self.subscribe(Time, names.TRIAL_START.name, self._on_trial_start,
                           input_qos(self.mode, 'newest'), sole=True, inactive=True)

    def stamp_of(self, t):
        """The header stamp of a message that holds for trial time ``t`` [s]: that
        instant on this node's ROS clock (lockstep: ``t`` of /clock), or now where the
        trial's start instant is not known (yet)."""
        ros_ns = None if self.trial_start is None else self.trial_start.ros_ns(t)
        if ros_ns is None:
            return self.get_clock().now().to_msg()
        return codecs.time_of_ns(ros_ns)

    def _on_trial_start(self, msg):
        before = self.trial_start.start_ns
        refused = self.trial_start.hear(nanoseconds(msg),
                                        self.get_clock().now().nanoseconds)
        if refused:
            self.reject(names.TRIAL_START.name, refused)
        elif before is not None and self.trial_start.start_ns > before:
            self.trial_time_moved((self.trial_start.start_ns - before) * 1e-9)

    def trial_time_moved(self, shift_s):
        """The trial's start moved ``shift_s`` [s] later (a pause): a node holding trial
        times from before moves them that much earlier here (default: it holds none)."""

    def publisher(self, msg_type, topic, qos):
        """A lifecycle publisher without default QoS-event handlers (see
        :func:`quiet_subscription`), QoS overridable by parameters."""
        return self.create_lifecycle_publisher(
            msg_type, topic, copy.copy(qos),
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False),
            qos_overriding_options=QoSOverridingOptions.with_default_policies())

    # The lifecycle.

    def on_configure(self, state):
        self.rejected.clear()
        self.second_publishers = {}
        self.sources = SourceGuard(self, self._second_publisher)
        before = self._entities()
        try:
            common = declare(self, COMMON_PARAMETERS)
            if common['mode'] not in names.MODES:
                raise ParameterError(f"mode must be one of {names.MODES}, got {common['mode']!r}")
            self.mode = common['mode']
            self.period = common['control_period_s']
            self.configure()
        except (ParameterError, ParameterException, ValueError) as err:
            self._destroy(self._new_since(before))
            self._forget_inputs()
            self.get_logger().error(f'configuration refused: {err}')
            return TransitionCallbackReturn.FAILURE
        # What configure and the node's callbacks create from now on is the trial's.
        self._owned = before
        self._entered('inactive')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        result = super().on_activate(state)
        self.active = True
        self.activate()
        self._entered('active')
        return result

    def on_deactivate(self, state):
        self.active = False
        self.deactivate()
        result = super().on_deactivate(state)
        self._entered('inactive')
        return result

    def on_cleanup(self, state):
        self._release()
        self._entered('unconfigured')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        if self.active:
            self.active = False
            self.deactivate()
        self._release()
        self._entered('finalized')
        return TransitionCallbackReturn.SUCCESS

    def _release(self):
        """Undo configure: :meth:`cleanup`, then destroy what it created."""
        if self._owned is None:
            return
        self.cleanup()
        self._destroy(self._new_since(self._owned))
        self._owned = None
        self._forget_inputs()
        self.trial_start = None
        self.mode = None
        self.period = None

    def _forget_inputs(self):
        """The inputs of destroyed subscriptions leave the status and its QoS look."""
        self._health.clear()
        self._inputs.clear()
        self._publisher_counts.clear()
        self._incompatible_on.clear()

    def _entered(self, label):
        self.lifecycle_state = label
        self._publish_diagnostics()

    def _entities(self):
        return {kind: list(getattr(self, kind)) for kind in _ENTITY_KINDS}

    def _new_since(self, before):
        """The entities created since ``before`` (:meth:`_entities`)."""
        return {kind: [e for e in getattr(self, kind) if all(e is not b for b in before[kind])]
                for kind in _ENTITY_KINDS}

    def _destroy(self, entities):
        for publisher in entities['publishers']:
            if isinstance(publisher, LifecyclePublisher):
                self.destroy_lifecycle_publisher(publisher)
            else:
                self.destroy_publisher(publisher)
        for subscription in entities['subscriptions']:
            self.destroy_subscription(subscription)
        for timer in entities['timers']:
            self.destroy_timer(timer)
        for client in entities['clients']:
            self.destroy_client(client)
        for service in entities['services']:
            self.destroy_service(service)

    def _change_state_if_offered(self, request, response, change_state):
        offered = offered_transitions(self)
        # A request by label is checked by rclpy itself.
        if request.transition.label or request.transition.id in offered:
            return change_state(request, response)
        self.get_logger().warning(
            f'change_state refused: transition {request.transition.id} is not offered in '
            f'state {self.lifecycle_state!r}')
        response.success = False
        return response

    # Parameters.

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

    def say(self, level, text):
        """Log ``text`` at ``level`` (``'info'``, ``'warning'`` or else error)."""
        # One call per severity: rclpy refuses two severities from one call site.
        logger = self.get_logger()
        if level == 'info':
            logger.info(text)
        elif level == 'warning':
            logger.warning(text)
        else:
            logger.error(text)

    # Refusals, second publishers and the status.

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
        """What the node does about a second publisher ``found``, said in the log line
        that reports it (default: it filters by content, as every input is)."""
        if self.mode == 'lockstep':
            return ('which message came from whom cannot be told: each period keeps the '
                    'first valid message, a later different one is refused and counted')
        return ('which message came from whom cannot be told: valid messages are taken '
                'in order, and the stranger\'s may be among them')

    def _status_tick(self):
        now = time.monotonic()
        self._rates = self._health.report(now)
        if self.lateness is not None:
            self._rates += self.lateness.report(now)
        self._look_for_incompatible_publishers()
        self._publish_diagnostics()

    def _look_for_incompatible_publishers(self):
        """Say once per publisher of an input whose QoS this node cannot match (rclpy's
        warning is an event handler, left out: it costs every wake-up)."""
        for topic, subscription in self._inputs.items():
            # The endpoints' details only when the publishers have changed: a count is
            # a tenth of their cost (see SourceGuard), and most ticks see no change.
            count = self.count_publishers(topic)
            if self._publisher_counts.get(topic) == count:
                continue
            self._publisher_counts[topic] = count
            for info in self.get_publishers_info_by_topic(topic):
                gid = bytes(info.endpoint_gid)
                if gid in self._incompatible:
                    continue
                compatibility, reason = qos_check_compatible(info.qos_profile,
                                                             subscription.qos_profile)
                if compatibility == QoSCompatibility.ERROR:
                    self._incompatible.add(gid)
                    self._incompatible_on[topic] += 1
                    self.get_logger().warning(
                        f'{topic}: the publisher of '
                        f'{info.node_namespace.rstrip("/")}/{info.node_name} offers a QoS '
                        f'this subscription cannot match ({reason.strip(" ;")}); no message '
                        'of it arrives (said once)')

    def matched_inputs(self):
        """``{topic: publishers}`` of every input: those its subscription matched, and
        those whose QoS cannot match (never waited for); on ``/diagnostics``
        (:data:`~formation_common.names.MATCHED_INPUTS_KEY`). A reliable message sent
        before a subscription matched may never arrive, even latched (Fast DDS loses a
        late-matched reader's history now and then, eProsima/Fast-DDS#3822), so a trial
        starts once every node matched the publishers the runner sees
        (:func:`formation_trials.trial_plan.wait_for_matching`)."""
        return {topic: subscription.get_publisher_count() + self._incompatible_on[topic]
                for topic, subscription in sorted(self._inputs.items())}

    def _publish_diagnostics(self):
        found = self.second_publishers.values()
        level = DiagnosticStatus.OK
        if self.rejected or found:
            level = DiagnosticStatus.WARN
        if any(f.source.motor for f in found):
            level = DiagnosticStatus.ERROR
        message = self.lifecycle_state + '; ' + (
            f'{sum(self.rejected.values())} messages refused' if self.rejected
            else 'no message refused')
        if found:
            message += '; second publisher on ' + ', '.join(sorted(f.topic for f in found))
        values = [(names.LIFECYCLE_STATE_KEY, self.lifecycle_state),
                  (names.MATCHED_INPUTS_KEY, ' '.join(
                      f'{topic}={count}' for topic, count in self.matched_inputs().items()))]
        if self._owned is not None:
            values += self._rates + self.status_values()
            if self.trial_start is not None and self.mode == 'realtime':
                start = self.trial_start.start_ns
                values.append(('trial start [s, ROS time]',
                               'not heard' if start is None else f'{start * 1e-9:.3f}'))
        values += [(f'rejected {topic}', str(count)) for topic, count in sorted(self.rejected.items())]
        values += sorted(f.diagnostic() for f in found)
        status = DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=message,
            hardware_id=self.get_namespace().strip('/') or self.get_name(),
            values=[KeyValue(key=key, value=str(value)) for key, value in values])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)

    def period_index(self, t):
        """The control period whose start is trial time ``t`` [s]."""
        return round(t / self.period)


#: What :meth:`ProjectNode.on_cleanup` destroys: rclpy.node.Node's public views.
_ENTITY_KINDS = ('publishers', 'subscriptions', 'timers', 'clients', 'services')


# rclpy (7.1) leaves no public way to answer a lifecycle request itself or to ask which
# transitions the current state offers; these two functions are the only places that
# reach into LifecycleNode, and tests/test_lifecycle.py fails if that changes.

def guard_change_state(node, guard):
    """Route ``node``'s ``change_state`` service through ``guard(request, response,
    change_state)``, where ``change_state`` is rclpy's own handler."""
    service = node._service_change_state
    change_state = service.callback
    service.callback = lambda request, response: guard(request, response, change_state)


def offered_transitions(node):
    """The ids of the transitions ``node``'s current state offers."""
    return {t[0] for t in node._state_machine.available_transitions}
