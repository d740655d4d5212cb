"""One trusted source per input: which node is meant to publish each topic that must
have exactly one publisher, and what a node makes of the publishers it sees there.

A trial's inputs each have one publisher: a robot's odometry one node of any name
(its dynamics node, or a real robot's driver, which the project does not know), its
command (``cmd_wheel_torque``, ``robot_loop/command``, ``cmd_vel``) and broadcast its
controller, its wheel efforts (``effort_controller/commands``) its ``robot_side`` node
or its controller, ``/reference`` the reference generator, ``/clock`` the clock owner, the
relayed bundles the range relay (:func:`expected_publisher`). Without DDS security
any process on the machine can add a publisher to one of them, and a message does
not say which publisher sent it (rclpy's message info carries no publisher id); the
ROS graph does say who publishes. A node that subscribes to such a topic looks at
its publishers now and then (:class:`formation_common.source_guard.SourceGuard`) and
hands them to a :class:`SourceWatch`, which decides what is news: a second
publisher, said once per stranger, named by its fully qualified node name (which
the stranger chose, so it names the intruder rather than proving who it is).

Nothing here imports rclpy or ROS message types.
"""

from dataclasses import dataclass

from formation_common import names

#: What rmw reports as a publisher's node before that participant has said which of
#: its nodes owns the endpoint (or for a plain DDS program, which has no node).
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'

#: The prefix of the ``/diagnostics`` value a node reports a second publisher under:
#: ``second publisher <topic>``, whose value names the strangers.
DIAGNOSTIC_PREFIX = 'second publisher '

#: A robot's topics, relative to its namespace, with the node of the robot that
#: publishes each (a tuple: any one of them), '' for one publisher of any name, or
#: None for the range relay (which is not in the namespace).
_ROBOT_SOURCES = {
    # Before odom, which it ends with.
    names.FORMATION_ODOM.name: names.ROBOT_SIDE_NODE,
    # A real robot's driver publishes it, under a name of its own.
    names.ODOM.name: '',
    names.JOINT_STATES.name: names.SIM_NODE,
    names.LOOP_INTERNALS.name: names.SIM_NODE,
    names.CMD_WHEEL_TORQUE.name: names.CONTROLLER_NODE,
    # The loop beside the motors, or a controller with output effort.
    names.EFFORT_COMMANDS.name: (names.ROBOT_SIDE_NODE, names.CONTROLLER_NODE),
    names.VELOCITY_COMMANDS.name: (names.ROBOT_SIDE_NODE,),
    names.CMD_VEL.name: names.CONTROLLER_NODE,
    names.LOOP_COMMAND.name: names.CONTROLLER_NODE,
    names.BROADCAST.name: names.CONTROLLER_NODE,
    names.INTERNALS.name: names.CONTROLLER_NODE,
    names.NEIGHBOUR_STATES.name: None,
    names.NEIGHBOUR_BROADCASTS.name: None,
}

#: The robot topics that reach a motor: a second publisher there stops the robot.
MOTOR_TOPICS = frozenset({names.CMD_WHEEL_TORQUE.name, names.EFFORT_COMMANDS.name,
                          names.VELOCITY_COMMANDS.name, names.CMD_VEL.name,
                          names.LOOP_COMMAND.name})

_GLOBAL_SOURCES = {
    names.CLOCK.name: '/' + names.CLOCK_NODE,
    names.REFERENCE.name: '/' + names.REFERENCE_GENERATOR_NODE,
    names.TRIAL_START.name: '/' + names.REFERENCE_GENERATOR_NODE,
}


@dataclass(frozen=True)
class Source:
    """Who must be a topic's only publisher.

    Attributes
    ----------
    node : str or None
        Its fully qualified node name; None when the node that watches does not know
        it (the topic has one publisher, whoever that is).
    motor : bool
        Whether the topic reaches a motor (a robot's command).
    also : tuple of str
        Other fully qualified names that may be the one publisher instead.
    """

    node: object = None
    motor: bool = False
    also: tuple = ()

    def names(self):
        """The fully qualified names that may publish it (none: any name)."""
        return (self.node, *self.also) if self.node else ()


@dataclass(frozen=True)
class Endpoint:
    """One publisher as the graph shows it.

    Attributes
    ----------
    node : str
        Fully qualified node name; '' while the graph does not know it yet.
    gid : str
        The endpoint's global id (hex), which tells two publishers of one node apart.
    """

    node: str
    gid: str

    def label(self):
        """The node's name, or a description of a publisher without one."""
        return self.node or f'a publisher of no known node (gid {self.gid[:16]})'


def endpoint(node_name, node_namespace, gid):
    """An :class:`Endpoint` from what the graph gives (``gid``: bytes or a sequence of ints)."""
    gid_hex = bytes(gid).hex()
    if not node_name or node_name == UNKNOWN_NODE_NAME:
        return Endpoint('', gid_hex)
    namespace = node_namespace.rstrip('/')
    return Endpoint(f'{namespace}/{node_name}', gid_hex)


def expected_publisher(topic):
    """The :class:`Source` of the absolute ``topic`` in a trial, or None for a topic
    that may have several publishers (``/diagnostics``) or is not the project's.

    A robot topic is recognized by its name relative to the robot's namespace,
    whatever the namespace format (``/robot_1/odom``: ``/robot_1/robot_sim``).
    """
    if topic in _GLOBAL_SOURCES:
        return Source(_GLOBAL_SOURCES[topic])
    for relative, node in _ROBOT_SOURCES.items():
        if topic.endswith('/' + relative) and len(topic) > len(relative) + 1:
            namespace = topic[:-len(relative) - 1]
            motor = relative in MOTOR_TOPICS
            if node is None:
                return Source('/' + names.RELAY_NODE, motor)
            if not node:
                return Source(None, motor)
            first, *rest = node if isinstance(node, tuple) else (node,)
            return Source(f'{namespace}/{first}', motor,
                          tuple(f'{namespace}/{other}' for other in rest))
    return None


@dataclass(frozen=True)
class SecondPublisher:
    """A topic that must have one publisher and has more.

    Attributes
    ----------
    topic : str
    source : Source
        Who was meant to be its only publisher.
    strangers : tuple of str
        The publishers other than the expected one (:meth:`Endpoint.label`); every
        publisher, when each bears the expected name (a stranger may take any name).
    """

    topic: str
    source: Source
    strangers: tuple

    def text(self):
        """One line naming the topic, the strangers and who was expected."""
        expected = (f'expected only {" or ".join(self.source.names())}' if self.source.node
                    else 'expected one publisher')
        return (f'{self.topic} has a second publisher: {", ".join(self.strangers)} '
                f'({expected})')

    def diagnostic(self):
        """``(key, value)`` of the ``/diagnostics`` value that reports it."""
        return DIAGNOSTIC_PREFIX + self.topic, ', '.join(self.strangers)


def reported(key, value):
    """The :class:`SecondPublisher` that a node's ``/diagnostics`` value ``key``:
    ``value`` reports (:meth:`SecondPublisher.diagnostic`), or None when it reports
    none or names a topic that is not the project's."""
    if not key.startswith(DIAGNOSTIC_PREFIX):
        return None
    topic = key[len(DIAGNOSTIC_PREFIX):]
    source = expected_publisher(topic)
    if source is None or not value:
        return None
    return SecondPublisher(topic, source, tuple(value.split(', ')))


class SourceWatch:
    """The topics a node takes from one trusted source each, and the second
    publishers seen on them so far.

    Parameters
    ----------
    patience : int
        How many looks at a topic a stranger whose node is not known yet may wait
        for its name before it is reported without one (the graph learns a
        publisher a moment before it learns the node that owns it).
    """

    def __init__(self, patience=2):
        self.patience = patience
        self.sources = {}
        self.crowded = set()
        self._told = {}
        self._waited = {}
        # Topics of a publisher of any name: the gid of the one seen alone first.
        self._incumbent = {}

    def watch(self, topic, source=None):
        """Take ``topic`` (absolute) from one publisher; ``source`` defaults to
        :func:`expected_publisher`."""
        self.sources[topic] = source or expected_publisher(topic) or Source()
        self._told.setdefault(topic, set())

    def needs_incumbent(self, topic):
        """Whether ``topic`` takes one publisher of any name and has not been seen
        with one alone yet (:meth:`seen_alone`)."""
        return not self.sources[topic].names() and topic not in self._incumbent

    def seen_alone(self, topic, found):
        """``topic``'s one publisher, the :class:`Endpoint` ``found``: on a topic of a
        publisher of any name, the first one seen alone is the trusted one, and a
        later second publisher the stranger."""
        self._incumbent.setdefault(topic, found.gid)

    def judge(self, topic, endpoints, final=False):
        """What the publishers ``endpoints`` of ``topic`` (a list of :class:`Endpoint`)
        are news of: a :class:`SecondPublisher` to report, or None.

        A topic seen with more than one publisher stays in :attr:`crowded`. Each
        stranger (by its gid) is reported once; one without a node name waits up to
        :attr:`patience` looks for it, unless ``final`` (the last look).
        """
        if len(endpoints) <= 1:
            return None
        self.crowded.add(topic)
        source = self.sources[topic]
        incumbent = self._incumbent.get(topic)
        if source.names():
            strangers = [e for e in endpoints if e.node not in source.names()]
        else:
            strangers = [e for e in endpoints if e.gid != incumbent]
        strangers = strangers or list(endpoints)
        told = self._told[topic]
        new = [e for e in strangers if e.gid not in told]
        if not new:
            return None
        if not final and any(not e.node for e in new):
            waited = self._waited.get(topic, 0)
            if waited < self.patience:
                self._waited[topic] = waited + 1
                return None
        self._waited.pop(topic, None)
        told.update(e.gid for e in new)
        return SecondPublisher(topic, source, tuple(e.label() for e in strangers))

