"""The names of the project's ROS graph: time modes, namespaces, nodes, and every
topic with its message type.

Every topic name the packages use comes from here. A robot's topics are relative
names, resolved inside the robot's namespace (``/robot_<id>/odom``): a node started
with ``-r __ns:=/robot_1`` publishes them there, and a node outside the namespace
(relay, clock, runner, tools) reaches them through :func:`robot_topic`. Types are
the ``pkg/msg/Name`` strings ROS tools print, so the ROS-free modules (bag files,
analysis) can name them too; :func:`formation_tools.qos_matching.message_class`
turns one into its class.
"""

import re
from dataclasses import dataclass

#: The two time modes: ``lockstep`` (simulated time on /clock, advanced when every
#: node has done its part of a period) and ``realtime`` (wall-clock timers).
MODES = ('lockstep', 'realtime')

#: Who moves a trial's robots: the project's dynamics nodes (``sim``), or plants that
#: are not the project's, each driven by a ``robot_side`` node (``external``: a real
#: robot's ros2_control, or another simulator serving the same interface).
PLANTS = ('sim', 'external')

#: What a controller sends its robot (its ``output`` parameter): wheel torques on
#: ``cmd_wheel_torque`` (the project's simulated robot), the same torques in the joint
#: order of a ros2_control JointGroupEffortController, or a body velocity set point
#: for a velocity-controlled robot (what diff_drive_controller takes).
OUTPUTS = ('wheel_torque', 'effort', 'velocity')

#: The namespace of one robot's nodes and topics; ``{id}`` is its integer id. A trial
#: may name its robots otherwise (the scenario's ``robot_namespace``, the
#: ``robot_namespace_format`` parameter of the nodes outside the robots').
ROBOT_NAMESPACE_FORMAT = '/robot_{id}'
#: The parameter that holds it in a node outside the robots' namespaces.
ROBOT_NAMESPACE_PARAM = 'robot_namespace_format'
_NAMESPACE = re.compile(r'(/[A-Za-z_][A-Za-z0-9_]*)+')

#: The package of the project's own message types (formation_interfaces).
INTERFACES = 'formation_interfaces/msg/'


@dataclass(frozen=True)
class Topic:
    """A topic's name (absolute, or relative to a robot's namespace) and message type."""

    name: str
    type: str


def namespace_format_refusal(namespace_format):
    """Why ``namespace_format`` cannot name the robots' namespaces, or None: an
    absolute ROS namespace with ``{id}`` once, as ``/robot_{id}`` or ``/fleet/tb3_{id}``
    (each token starting with a letter or an underscore)."""
    if not isinstance(namespace_format, str) or namespace_format.count('{id}') != 1:
        return f'a robot namespace format holds {{id}} once, got {namespace_format!r}'
    if not _NAMESPACE.fullmatch(namespace_format.replace('{id}', '1')):
        return (f'robot namespace format {namespace_format!r} is not an absolute ROS namespace '
                "(tokens of letters, digits and '_', none starting with a digit)")
    return None


def robot_namespace(robot_id, namespace_format=ROBOT_NAMESPACE_FORMAT):
    """The namespace of robot ``robot_id``: ``/robot_<id>`` by default."""
    return namespace_format.format(id=robot_id)


def robot_topic(robot_id, topic, namespace_format=ROBOT_NAMESPACE_FORMAT):
    """The absolute name of robot ``robot_id``'s ``topic`` (a :class:`Topic` or a name)."""
    name = topic.name if isinstance(topic, Topic) else topic
    return f'{robot_namespace(robot_id, namespace_format)}/{name}'


def robot_node(robot_id, node, namespace_format=ROBOT_NAMESPACE_FORMAT):
    """The fully qualified name of robot ``robot_id``'s node ``node``."""
    return f'{robot_namespace(robot_id, namespace_format)}/{node}'


@dataclass(frozen=True)
class RobotNames:
    """The names of every robot's namespace, topics and nodes in one trial, whose
    namespaces follow ``namespace_format`` (checked by whoever takes it from a user:
    :func:`namespace_format_refusal`)."""

    namespace_format: str = ROBOT_NAMESPACE_FORMAT

    def namespace(self, robot_id):
        """Robot ``robot_id``'s namespace."""
        return robot_namespace(robot_id, self.namespace_format)

    def topic(self, robot_id, topic):
        """The absolute name of robot ``robot_id``'s ``topic``."""
        return robot_topic(robot_id, topic, self.namespace_format)

    def node(self, robot_id, node):
        """The fully qualified name of robot ``robot_id``'s node ``node``."""
        return robot_node(robot_id, node, self.namespace_format)


# Node names (a robot's nodes live in its namespace).
REFERENCE_GENERATOR_NODE = 'reference_generator'
RELAY_NODE = 'range_relay'
CLOCK_NODE = 'lockstep_clock'
SIM_NODE = 'robot_sim'
CONTROLLER_NODE = 'formation_controller'
RECORDER_NODE = 'trial_recorder'
MARKERS_NODE = 'trial_markers'
RUNNER_NODE = 'trial_runner'
COLLISION_MONITOR_NODE = 'collision_monitor'
#: The node beside a real robot's motors (formation_robot.node): the loop and the
#: stop gate, writing to the robot's ros2_control forward command controller.
ROBOT_SIDE_NODE = 'robot_side'
LIFECYCLE_MANAGER_NODE = 'lifecycle_manager'

#: The robot's wheel joints, named in every interface, never indexed: the right wheel
#: is wheel 1 of the paper, whose speed is ``(v + b w) / r``.
WHEEL_JOINTS = ('right_wheel_joint', 'left_wheel_joint')

#: The common world frame of every pose (REP-105): the simulation's ground truth.
WORLD_FRAME = 'map'

# Topics of the whole trial.
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock')
REFERENCE = Topic('/reference', INTERFACES + 'ReferenceSample')
DIAGNOSTICS = Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
TRIAL_SCENARIO = Topic('/trial/scenario', 'std_msgs/msg/String')
#: Realtime: the instant (ROS time) the trial's time counts from, published by the
#: reference generator, the owner of the trial's time (:mod:`formation_common.trial_time`).
TRIAL_START = Topic('/trial/start_time', 'builtin_interfaces/msg/Time')
TRIAL_PROVENANCE = Topic('/trial/provenance', 'std_msgs/msg/String')
TRIAL_MARKERS = Topic('/trial/markers', 'visualization_msgs/msg/MarkerArray')
#: The transform tree: with the project's simulated plants, each dynamics node's
#: map -> <namespace>/base_link and its wheels at the odometry's rate; with external
#: plants, the robot's own stack's. The standalone recorder can write it into a bag
#: from the odometry where a graph has none (:mod:`formation_tools.tf_bag`).
TF = Topic('/tf', 'tf2_msgs/msg/TFMessage')
#: The frames fixed to each robot's base (its caster), latched.
TF_STATIC = Topic('/tf_static', 'tf2_msgs/msg/TFMessage')

# Topics of one robot, relative to its namespace.
ODOM = Topic('odom', 'nav_msgs/msg/Odometry')
#: With external plants: the robot's odometry for the nodes that run the formation
#: (its controller, the range relay, the runner), the newest of the driver's ``odom``
#: once per control period, republished by its ``robot_side`` node. A driver publishes
#: 200 Hz or more, which the robot side needs and they do not.
FORMATION_ODOM = Topic('formation/odom', 'nav_msgs/msg/Odometry')
#: The parameter of the controller and of the relay that names the odometry they
#: read, relative to each robot's namespace (``odom`` or :data:`FORMATION_ODOM`).
ODOMETRY_TOPIC_PARAM = 'odometry_topic'


def formation_odometry(plants):
    """The odometry topic the nodes that run the formation read on ``plants``: the
    dynamics node's ``odom`` (published at the control rate), or an external plant's
    through its robot side (:data:`FORMATION_ODOM`)."""
    return FORMATION_ODOM if plants == 'external' else ODOM


JOINT_STATES = Topic('joint_states', 'sensor_msgs/msg/JointState')
#: The URDF of the simulated robot (robot_sim_node.urdf), latched, for
#: robot_state_publisher and RViz.
ROBOT_DESCRIPTION = Topic('robot_description', 'std_msgs/msg/String')
CMD_WHEEL_TORQUE = Topic('cmd_wheel_torque', 'sensor_msgs/msg/JointState')
CMD_VEL = Topic('cmd_vel', 'geometry_msgs/msg/TwistStamped')
EFFORT_COMMANDS = Topic('effort_controller/commands', 'std_msgs/msg/Float64MultiArray')
#: Wheel speeds [rad/s] in the joint order of a ros2_control JointGroupVelocityController.
VELOCITY_COMMANDS = Topic('velocity_controller/commands', 'std_msgs/msg/Float64MultiArray')
BROADCAST = Topic('radio/broadcast', INTERFACES + 'Broadcast')
NEIGHBOUR_STATES = Topic('radio/neighbour_states', INTERFACES + 'NeighbourStates')
NEIGHBOUR_BROADCASTS = Topic('radio/neighbour_broadcasts', INTERFACES + 'NeighbourBroadcasts')
INTERNALS = Topic('internals', INTERFACES + 'ControllerInternals')

#: The value of every node's status that names its lifecycle state.
LIFECYCLE_STATE_KEY = 'lifecycle state'
#: The /diagnostics key of the publishers each input of a node matched: ``topic=count``
#: separated by spaces (:meth:`formation_common.lifecycle.ProjectNode.matched_inputs`).
MATCHED_INPUTS_KEY = 'inputs matched'
#: The value of a robot side's status (realtime) that says why its own proximity stop
#: last engaged ('never engaged' if it did not), which the runner reads.
PROXIMITY_STOP_KEY = 'proximity stop'
PROXIMITY_NEVER = 'never engaged'

# The keys of the values of the clock owner's stall report (its ERROR status on
# /diagnostics), which the runner reads.
#: The period time [s] at which the lockstep exchange stalled.
STALL_AT_KEY = 'stalled_at_s'
#: The nodes that published nothing when asked: fully qualified names, comma-separated.
STALL_SILENT_KEY = 'silent'
#: The first node behind in the chain of each waiting robot's period, '; '-separated.
STALL_BEHIND_KEY = 'behind'

#: The kinematic command the controller sends the loop beside the motors instead of
#: wheel torques (torque_loop at: robot), holding from its ``t_s``
#: (:mod:`formation_loops.robot_loop`).
LOOP_COMMAND = Topic('robot_loop/command', INTERFACES + 'LoopCommand')
#: What that loop publishes of itself once per control period: its torque at ``t_s``
#: and its internals (Theta_hat).
LOOP_INTERNALS = Topic('robot_loop/internals', INTERFACES + 'LoopInternals')

# The safety path (formation_safety): stops that take priority over the controller,
# heeded by each robot's dynamics node. Both are std_msgs/Bool states published latched
# (formation_common.qos.STOP_QOS): the latest value holds.
#: A robot's own stop, sent by the collision monitor: True stops the robot, False
#: releases that stop (a person's, or the monitor's own tool's, decision).
SAFETY_STOP = Topic('safety_stop', 'std_msgs/msg/Bool')
#: The emergency stop of every robot: True stops them all; only a False releases it.
E_STOP = Topic('/e_stop', 'std_msgs/msg/Bool')
#: The collision monitor's state, latched (formation_common.qos.STOP_QOS), sent with
#: every change and once a second while active: every stop in force, why and since
#: when, and the e-stop's (what the runner reads of it).
MONITOR_STATE = Topic('/collision_monitor/state', INTERFACES + 'MonitorState')
#: The collision monitor's status on /diagnostics is named ``<its fully qualified
#: name>`` + this (diagnostic_updater's ``node: task`` form); its values name each stop
#: in force, ``robot_<id>`` (:data:`STOP_KEY_FORMAT`) or :data:`E_STOP_KEY`, with its reason.
STOPS_STATUS_SUFFIX = ': stops'
STOP_KEY_FORMAT = 'robot_{id}'
E_STOP_KEY = 'e_stop'


@dataclass(frozen=True)
class Service:
    """A service's name (relative to its node when it starts with ``~/``) and type."""

    name: str
    type: str


# The lifecycle manager (formation_trials.lifecycle_manager): its one service, as
# Nav2's ManageLifecycleNodes, whose ``command`` is one of ManageTrial's constants
# (STARTUP, PAUSE, RESUME, RESET, SHUTDOWN, IS_ACTIVE), and its parameters.
MANAGER_SERVICE = Service('~/manage_trial', 'formation_interfaces/srv/ManageTrial')
#: The fully qualified names of the nodes it manages (string array, read-only).
MANAGER_NODE_NAMES_PARAM = 'node_names'
#: Whether it starts them up by itself once it runs (bool, read-only).
MANAGER_AUTOSTART_PARAM = 'autostart'
#: Seconds each step of a request may take (float, read-only).
MANAGER_TRANSITION_TIMEOUT_PARAM = 'transition_timeout_s'
#: Seconds ``is_active`` waits for the nodes' states (float, read-only).
MANAGER_STATE_TIMEOUT_PARAM = 'state_timeout_s'
