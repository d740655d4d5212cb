"""The lifecycle client of the trial runner and of the lifecycle manager node: drives
the transitions of many lifecycle nodes at once.

There is no ``ros2 lifecycle`` in the venv, and the runner needs more than one
blocking call per node: every node of a trial is asked at once (a trial has up to
hundreds), and a lost answer must be recovered without running a transition twice.
:class:`ServiceCaller` is the one service helper (find the service within a deadline,
await an answer for a while, call again), in the spirit of ros2_control's
``controller_manager`` ``service_caller``; :func:`change_states` builds the
lifecycle protocol on it, :func:`get_states` asks where many nodes are (the lifecycle
manager, :mod:`formation_trials.lifecycle_manager`, plans from there),
:func:`lifecycle_state` and :func:`available_transitions` the queries of ``ros2
lifecycle`` (:mod:`formation_tools.programs.ros2`), and
:mod:`formation_tools.param_client` the parameter services. Kept apart from the
trial so that it can be tested against a fake lifecycle server, without processes.
"""

import enum
import time

import rclpy
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState

#: The primary state each transition the runner or the lifecycle manager asks for
#: starts from and ends in.
TRANSITION_STATES = {
    Transition.TRANSITION_CONFIGURE: (State.PRIMARY_STATE_UNCONFIGURED,
                                      State.PRIMARY_STATE_INACTIVE),
    Transition.TRANSITION_ACTIVATE: (State.PRIMARY_STATE_INACTIVE, State.PRIMARY_STATE_ACTIVE),
    Transition.TRANSITION_DEACTIVATE: (State.PRIMARY_STATE_ACTIVE, State.PRIMARY_STATE_INACTIVE),
    Transition.TRANSITION_CLEANUP: (State.PRIMARY_STATE_INACTIVE,
                                    State.PRIMARY_STATE_UNCONFIGURED),
    Transition.TRANSITION_UNCONFIGURED_SHUTDOWN: (State.PRIMARY_STATE_UNCONFIGURED,
                                                  State.PRIMARY_STATE_FINALIZED),
    Transition.TRANSITION_INACTIVE_SHUTDOWN: (State.PRIMARY_STATE_INACTIVE,
                                              State.PRIMARY_STATE_FINALIZED),
    Transition.TRANSITION_ACTIVE_SHUTDOWN: (State.PRIMARY_STATE_ACTIVE,
                                            State.PRIMARY_STATE_FINALIZED),
}

#: Seconds without an answer before the runner asks a node for its state.
ANSWER_WAIT_S = 5.0


class TransitionFailed(Exception):
    """A lifecycle node that offered no service or refused a transition."""

    def __init__(self, fqn, reason):
        super().__init__(f'{fqn}: {reason}')
        self.fqn = fqn
        self.reason = reason


class Fate(enum.Enum):
    """What became of a request that has gone unanswered for a while."""

    #: Nothing is known: wait on.
    UNKNOWN = 'unknown'
    #: The server did it; only its answer was lost.
    CARRIED_OUT = 'carried out'
    #: The server never got it: send it again.
    NOT_RECEIVED = 'not received'


class ServiceCaller:
    """A client of one service whose every wait ends by one ``deadline`` (monotonic s).

    As ros2_control's ``service_caller``, it waits for the service, awaits each
    answer for a bounded time and calls again; unlike it, a request is sent before
    its answer is awaited (so that many servers work at once), and it is sent again
    only when the caller knows it never arrived: a request that is not idempotent
    is never repeated blindly.
    """

    def __init__(self, node, executor, srv_type, name, deadline):
        self._node = node
        self._executor = executor
        self.client = node.create_client(srv_type, name)
        self.deadline = deadline

    def destroy(self):
        """Remove the client from its node."""
        self._node.destroy_client(self.client)

    def wait_for_service(self, waiting=None):
        """Whether the service appeared by the deadline; ``waiting()`` is called
        every 0.2 s meanwhile."""
        while not self.client.wait_for_service(timeout_sec=0.2):
            if waiting is not None:
                waiting()
            if time.monotonic() > self.deadline:
                return False
        return True

    def send(self, request):
        """Send ``request``; its future."""
        return self.client.call_async(request)

    def _spin(self, future, seconds):
        rclpy.spin_until_future_complete(
            self._node, future, executor=self._executor,
            timeout_sec=max(0.1, min(seconds, self.deadline - time.monotonic())))
        return future.done()

    def call(self, request, seconds):
        """The answer to ``request`` within ``seconds`` (and the deadline), or None."""
        future = self.send(request)
        return future.result() if self._spin(future, seconds) else None

    def query(self, request, answer_wait_s=1.0):
        """The answer to ``request``, which may be repeated without harm (a query, or
        setting a value): the service awaited, the request sent again after every
        ``answer_wait_s`` without an answer, until the deadline.

        Raises
        ------
        TimeoutError
            Naming the service, when it did not appear or answer by the deadline.
        """
        if not self.wait_for_service():
            raise TimeoutError(f'{self.client.srv_name}: no such service')
        return self.answer(self.send(request), request, answer_wait_s,
                           lambda: Fate.NOT_RECEIVED)

    def answer(self, future, request, answer_wait_s, fate):
        """The answer to ``future``, a call of ``request``.

        After every ``answer_wait_s`` without it, ``fate()`` says what became of the
        request (:class:`Fate`): not received, it is sent again in place of the
        first; carried out, there is no answer to wait for and None is returned.

        Raises
        ------
        TimeoutError
            At the deadline without an answer.
        """
        while not self._spin(future, answer_wait_s):
            if time.monotonic() >= self.deadline:
                raise TimeoutError(self.client.srv_name)
            verdict = fate()
            if verdict is Fate.CARRIED_OUT:
                return None
            if verdict is Fate.NOT_RECEIVED:
                self.client.remove_pending_request(future)
                future = self.send(request)
        return future.result()


def get_states(node, executor, fqns, timeout=5.0, waiting=None):
    """``{fqn: state id}`` of the lifecycle nodes ``fqns``, all asked at once.

    Asking for a state changes nothing, so a question left unanswered for
    :data:`ANSWER_WAIT_S` is asked again.

    Raises
    ------
    TransitionFailed
        Naming the first node that offers no ``get_state`` service, or gives no
        answer, within ``timeout``.
    """
    deadline = time.monotonic() + timeout
    getters = {fqn: ServiceCaller(node, executor, GetState, f'{fqn}/get_state', deadline)
               for fqn in fqns}
    request = GetState.Request()
    try:
        for fqn in fqns:
            if not getters[fqn].wait_for_service(waiting):
                raise TransitionFailed(fqn, 'no lifecycle service')
        futures = {fqn: getters[fqn].send(request) for fqn in fqns}
        states = {}
        for fqn in fqns:
            try:
                answer = getters[fqn].answer(futures[fqn], request, ANSWER_WAIT_S,
                                             lambda: Fate.NOT_RECEIVED)
            except TimeoutError:
                raise TransitionFailed(fqn, 'no answer') from None
            states[fqn] = answer.current_state.id
        return states
    finally:
        for caller in getters.values():
            caller.destroy()


class LifecycleClients:
    """The ``change_state`` and ``get_state`` clients of lifecycle nodes, kept from
    one request to the next (:func:`change_states` ``clients``). A client made anew
    for each transition must be discovered anew by every node it calls; through a
    discovery server that can take seconds, and a request sent before the node has
    matched it is lost (a trial across hosts once lost its clock's activation so)."""

    def __init__(self, node, executor):
        self._node = node
        self._executor = executor
        self._callers = {}

    def caller(self, srv_type, name, deadline):
        """The :class:`ServiceCaller` of service ``name``, waiting until ``deadline``."""
        caller = self._callers.get(name)
        if caller is None:
            caller = self._callers[name] = ServiceCaller(self._node, self._executor, srv_type,
                                                         name, deadline)
        caller.deadline = deadline
        return caller

    def destroy(self):
        """Remove every client from the node."""
        for caller in self._callers.values():
            caller.destroy()
        self._callers = {}


def change_states(node, executor, fqns, transition, timeout=30.0, waiting=None, states=None,
                  clients=None):
    """Ask the lifecycle nodes ``fqns`` for ``transition``, all at once; wait for all.

    ``states``: the primary states ``(start, goal)`` of a transition that
    :data:`TRANSITION_STATES` does not list (cleanup, shutdown: what the node's
    ``get_available_transitions`` says). ``clients``: a :class:`LifecycleClients` to
    take the clients from and keep them in (default: made for this call only).

    ``waiting`` is called while services are awaited (the runner checks its
    processes there). An answer can be lost: the service may reply before it has
    matched this client's response reader (seen under load, once in a CI run). A
    node that has not answered within :data:`ANSWER_WAIT_S` is asked for its state
    (its single-threaded executor answers after any transition it is running): in
    the target state it has done it; still in the start state, it never got the
    request, which is sent again. A node that has moved on refuses the transition
    a second time, so the request is never repeated blindly.

    Raises
    ------
    TransitionFailed
        Naming the first node that offers no ``change_state`` service within
        ``timeout`` or does not succeed.
    """
    deadline = time.monotonic() + timeout
    own = clients is None
    if own:
        clients = LifecycleClients(node, executor)
    changers = {fqn: clients.caller(ChangeState, f'{fqn}/change_state', deadline) for fqn in fqns}
    getters = {fqn: clients.caller(GetState, f'{fqn}/get_state', deadline) for fqn in fqns}
    start_state, goal_state = states or TRANSITION_STATES[transition]
    request = ChangeState.Request()
    request.transition.id = transition

    def fate(fqn):
        state = getters[fqn].call(GetState.Request(), ANSWER_WAIT_S)
        if state is None:
            return Fate.UNKNOWN
        current = state.current_state.id
        if current == goal_state:
            return Fate.CARRIED_OUT
        return Fate.NOT_RECEIVED if current == start_state else Fate.UNKNOWN

    try:
        for fqn in fqns:
            for caller in (changers[fqn], getters[fqn]):
                if not caller.wait_for_service(waiting):
                    raise TransitionFailed(fqn, 'no lifecycle service')
        futures = {fqn: changers[fqn].send(request) for fqn in fqns}
        for fqn in fqns:
            try:
                answer = changers[fqn].answer(futures[fqn], request, ANSWER_WAIT_S,
                                              lambda fqn=fqn: fate(fqn))
            except TimeoutError:
                raise TransitionFailed(fqn, 'no answer') from None
            # A refusal can answer the request sent again: the node's get_state may be
            # answered before it took the first request (two services, no order
            # between them), and the first did the transition. Its state tells.
            if answer is not None and not answer.success and fate(fqn) is not Fate.CARRIED_OUT:
                raise TransitionFailed(fqn, 'refused')
    finally:
        if own:
            clients.destroy()


def lifecycle_state(node, executor, fqn, timeout=5.0):
    """``(label, id)`` of the current state of the lifecycle node ``fqn``.

    Raises
    ------
    TimeoutError
        When it offers no ``get_state`` or does not answer within ``timeout``.
    """
    caller = ServiceCaller(node, executor, GetState, f'{fqn}/get_state',
                           time.monotonic() + timeout)
    try:
        state = caller.query(GetState.Request()).current_state
    finally:
        caller.destroy()
    return state.label, state.id


def available_transitions(node, executor, fqn, timeout=5.0):
    """The transitions ``fqn`` offers in its current state: lifecycle_msgs
    ``TransitionDescription`` (``transition.label``, ``transition.id``,
    ``start_state``, ``goal_state``).

    Raises
    ------
    TimeoutError
        As :func:`lifecycle_state`.
    """
    caller = ServiceCaller(node, executor, GetAvailableTransitions,
                           f'{fqn}/get_available_transitions', time.monotonic() + timeout)
    try:
        return list(caller.query(GetAvailableTransitions.Request()).available_transitions)
    finally:
        caller.destroy()
