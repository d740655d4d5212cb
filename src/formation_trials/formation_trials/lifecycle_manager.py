"""``lifecycle_manager``: the nodes of a trial brought up, paused, resumed, reset
and shut down by service calls, as nav2_lifecycle_manager does for Nav2.

    lifecycle_manager --ros-args --params-file params.yaml

For a user who starts a trial's nodes by hand (``ros2 run`` per node) rather than
with the trial runner: the params file that ``params SCENARIO`` (and the runner)
writes names the trial's nodes in its ``/lifecycle_manager`` section
(``node_names``, :func:`formation_trials.params.managed_nodes`). Its one service,
``~/manage_trial`` (``formation_interfaces/srv/ManageTrial``, as Nav2's
``ManageLifecycleNodes``), takes a ``command``:

- ``STARTUP``: configure every node, then activate them, the reference generator
  and the clock last, so that the trial's time starts when everything else is
  active (:mod:`formation_trials.manager_plan` decides the order);
- ``PAUSE``: deactivate the node that owns the trial's time (the clock in
  lockstep, the reference generator in realtime), so the trial waits where it is;
  ``RESUME``: activate every inactive node again;
- ``RESET``: deactivate and clean up every node, so that a following startup
  configures them for another trial;
- ``SHUTDOWN``: deactivate and shut down every node;
- ``IS_ACTIVE``: whether every managed node is active (asked of them).

Each request starts from where the nodes are (asked with ``get_state``) and does
what is left: a startup after one that failed (a node not started yet) configures
and activates the rest. A call answers ``success: false`` with a message naming the
node and the transition that failed (or the command it does not know), and never waits longer than
``transition_timeout_s`` per step: the transitions go through
:mod:`formation_tools.lifecycle_client`, the trial runner's own client (the runner
does not use this node). The calls run on a client node of its own
(``<name>_client``) with an executor of its own, spun inside the service callback,
so that the manager answers one request at a time, in order. Its state (the last
request, its result, each node's state as last seen) is on ``/diagnostics`` every
second and after every request.
"""

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from lifecycle_msgs.msg import State, Transition
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import ParameterDescriptor
from formation_interfaces.srv import ManageTrial

from formation_common import names
from formation_common.executor import make_executor, run_node
from formation_common.parameters import Param, ParameterError, declare
from formation_common.qos import DIAGNOSTICS_QOS
from formation_trials import manager_plan
from formation_tools.lifecycle_client import TransitionFailed, change_states, get_states

#: The lifecycle's primary states by id, as :mod:`formation_trials.manager_plan` names them.
STATE_LABELS = {State.PRIMARY_STATE_UNCONFIGURED: manager_plan.UNCONFIGURED,
                State.PRIMARY_STATE_INACTIVE: manager_plan.INACTIVE,
                State.PRIMARY_STATE_ACTIVE: manager_plan.ACTIVE,
                State.PRIMARY_STATE_FINALIZED: manager_plan.FINALIZED}

#: The transition of each plan step, and how a message says it.
TRANSITIONS = {
    'configure': (Transition.TRANSITION_CONFIGURE, 'configure'),
    'activate': (Transition.TRANSITION_ACTIVATE, 'activate'),
    'deactivate': (Transition.TRANSITION_DEACTIVATE, 'deactivate'),
    'cleanup': (Transition.TRANSITION_CLEANUP, 'clean up'),
    'unconfigured_shutdown': (Transition.TRANSITION_UNCONFIGURED_SHUTDOWN, 'shut down'),
    'inactive_shutdown': (Transition.TRANSITION_INACTIVE_SHUTDOWN, 'shut down'),
}

#: The request each command carries out (None: the state question).
COMMANDS = {ManageTrial.Request.STARTUP: 'startup', ManageTrial.Request.PAUSE: 'pause',
            ManageTrial.Request.RESUME: 'resume', ManageTrial.Request.RESET: 'reset',
            ManageTrial.Request.SHUTDOWN: 'shutdown', ManageTrial.Request.IS_ACTIVE: None}

#: Seconds between two reports on /diagnostics.
DIAGNOSTICS_PERIOD_S = 1.0


class LifecycleManagerNode(Node):
    """The ``lifecycle_manager`` node; see the module docstring.

    Raises
    ------
    ParameterError
        For a bad parameter, naming it (the process then ends with status 2).
    """

    def __init__(self, **kwargs):
        super().__init__(names.LIFECYCLE_MANAGER_NODE, **kwargs)
        self.node_names = self._declare_node_names()
        try:
            p = declare(self, [
                Param(names.MANAGER_AUTOSTART_PARAM, False,
                      'start the nodes up (configure, activate) as soon as the manager runs'),
                Param(names.MANAGER_TRANSITION_TIMEOUT_PARAM, 30.0,
                      'seconds each step of a request (a transition of a group of nodes, '
                      'or finding where they are) may take before it fails', low=0.0,
                      high=3600.0, positive=True),
                Param(names.MANAGER_STATE_TIMEOUT_PARAM, 5.0,
                      'seconds is_active waits for every node to say its state', low=0.0,
                      high=3600.0, positive=True),
            ])
        except ParameterException as err:
            raise ParameterError(str(err)) from None
        self.autostart = p[names.MANAGER_AUTOSTART_PARAM]
        self.transition_timeout_s = p[names.MANAGER_TRANSITION_TIMEOUT_PARAM]
        self.state_timeout_s = p[names.MANAGER_STATE_TIMEOUT_PARAM]
        #: Each node's state as last seen ('unknown' before, and after a failed step).
        self.states = dict.fromkeys(self.node_names, 'unknown')
        #: ``(request, success, message)`` of the last request, or None.
        self.last = None
        self._client = Node(f'{self.get_name()}_client', namespace=self.get_namespace(),
                            context=self.context)
        self._client_executor = make_executor()
        self._client_executor.add_node(self._client)
        # Transient local, as every node of the project publishes /diagnostics: it
        # matches volatile and transient-local subscribers alike.
        self._diagnostics = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS.name,
                                                  DIAGNOSTICS_QOS)
        self.create_service(ManageTrial, names.MANAGER_SERVICE.name, self._handle)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics, clock=steady)
        self._autostart = (self.create_timer(0.0, self._start_by_itself, clock=steady)
                           if self.autostart else None)
        self.get_logger().info(f'managing {len(self.node_names)} nodes'
                               + ('; starting them up' if self.autostart else ''))

    def _declare_node_names(self):
        descriptor = ParameterDescriptor(
            description='fully qualified names of the lifecycle nodes to manage',
            read_only=True)
        try:
            value = self.declare_parameter(names.MANAGER_NODE_NAMES_PARAM,
                                           Parameter.Type.STRING_ARRAY, descriptor).value
            return manager_plan.check_node_names(value)
        except (ParameterException, ValueError) as err:
            raise ParameterError(f'{names.MANAGER_NODE_NAMES_PARAM}: {err}') from None

    def _handle(self, call, response):
        if call.command not in COMMANDS:
            response.success = False
            response.message = (f'unknown command {call.command}: one of '
                                + ', '.join(f'{code} ({request or "is_active"})'
                                            for code, request in COMMANDS.items()))
        elif COMMANDS[call.command] is None:
            response.success, response.message = self.is_active()
        else:
            response.success, response.message = self.carry_out(COMMANDS[call.command])
        return response

    def _start_by_itself(self):
        self._autostart.cancel()
        self.carry_out('startup')

    def _ask_states(self, timeout):
        """Every node's state label, asked now (:func:`get_states`)."""
        ids = get_states(self._client, self._client_executor, self.node_names, timeout)
        found = {fqn: STATE_LABELS.get(state, f'in transition ({state})')
                 for fqn, state in ids.items()}
        self.states.update(found)
        return found

    def carry_out(self, request):
        """Carry out ``request`` (one of :data:`formation_trials.manager_plan.REQUESTS`);
        ``(success, message)``."""
        start = time.monotonic()
        step = None
        try:
            steps = manager_plan.plan(request, self.node_names,
                                      self._ask_states(self.transition_timeout_s))
            for step in steps:
                transition, _ = TRANSITIONS[step.transition]
                change_states(self._client, self._client_executor, list(step.nodes), transition,
                              self.transition_timeout_s)
                self.states.update(dict.fromkeys(
                    step.nodes, manager_plan.TRANSITIONS[step.transition][1]))
            counts = {}
            for done_step in steps:
                label = TRANSITIONS[done_step.transition][1]
                counts[label] = counts.get(label, 0) + len(done_step.nodes)
            done = ', '.join(f'{label} {count}' for label, count in counts.items())
            result = (True, f'{request}: {done or "nothing to do"}; nodes '
                            f'{manager_plan.summary(self.states)}')
        except manager_plan.PlanError as err:
            result = (False, str(err))
        except TransitionFailed as err:
            if step is None:
                what = f'could not say its state within {self.transition_timeout_s:g} s'
            else:
                what = f'could not {TRANSITIONS[step.transition][1]}'
                self.states.update(dict.fromkeys(step.nodes, 'unknown'))
            result = (False, f'{request}: {err.fqn} {what}: {err.reason}')
        self.last = (request, *result)
        line = f'{result[1]} ({time.monotonic() - start:.1f} s)'
        # rclpy refuses two severities from one call site.
        if result[0]:
            self.get_logger().info(line)
        else:
            self.get_logger().error(line)
        self._publish_diagnostics()
        return result

    def is_active(self):
        """``(whether every managed node is active, a message naming those that are not)``."""
        try:
            states = self._ask_states(self.state_timeout_s)
        except TransitionFailed as err:
            return False, (f'{err.fqn} could not say its state within '
                           f'{self.state_timeout_s:g} s: {err.reason}')
        idle = [f'{fqn} ({state})' for fqn, state in states.items()
                if state != manager_plan.ACTIVE]
        if idle:
            return False, 'not active: ' + ', '.join(idle)
        return True, f'every node active ({len(states)})'

    def _publish_diagnostics(self):
        level, message = DiagnosticStatus.OK, 'no request yet'
        if self.last is not None:
            _, success, message = self.last
            level = DiagnosticStatus.OK if success else DiagnosticStatus.ERROR
        values = [KeyValue(key='nodes', value=manager_plan.summary(self.states)),
                  KeyValue(key='last request', value=self.last[0] if self.last else ''),
                  KeyValue(key=names.MANAGER_AUTOSTART_PARAM, value=str(self.autostart))]
        values += [KeyValue(key=f'state {fqn}', value=state) for fqn, state in self.states.items()]
        msg = DiagnosticArray(status=[DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=message,
            hardware_id=self.get_fully_qualified_name(), values=values)])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)

    def before_stop(self, executor):
        """Nothing to finish: the managed nodes stay as they are, as with Nav2's
        manager (``~/shutdown`` shuts them down)."""

    def destroy_node(self):
        self._client_executor.shutdown()
        self._client.destroy_node()
        return super().destroy_node()


def main(args=None):
    """Entry point of ``ros2 run formation_trials lifecycle_manager``; a bad parameter
    ends it with status 2 and one line naming it."""
    try:
        return run_node(LifecycleManagerNode, args)
    except ParameterError as err:
        print(f'lifecycle_manager: {err}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
