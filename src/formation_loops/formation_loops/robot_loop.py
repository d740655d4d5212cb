"""The seam between a network-rate controller and the loop that runs beside a robot's
motors.

A real robot never closes its torque loop over a network: the motor-level loop runs
beside the motors (ros2_control at 0.1-1 kHz, drives faster) and the network carries
set points. :class:`RobotLoop` is that loop's interface. The dynamics node (and the
centralized simulation) run one loop per robot, every integration substep, on the
robot's own current state and the latest set point it was sent; the loop returns the
wheel torques for that substep. Which loop runs is a name, looked up in the
entry-point group :data:`ENTRY_POINT_GROUP` the way ros2_control's controller manager
loads controllers by name, so the dynamics package never imports the package a loop
comes from, and a real robot's own loop takes the same place.

A package offers a loop in its ``setup.py``::

    entry_points={'formation_loops.robot_loops': [
        'formation_torque = formation_loops.torque_loop:FormationTorqueLoop']}

This module imports neither rclpy nor message types: loops are plain Python, tested
without ROS.
"""

import abc
import importlib.metadata
import math
from dataclasses import dataclass

#: The entry-point group robot-side loops are registered in.
ENTRY_POINT_GROUP = 'formation_loops.robot_loops'


class RobotLoopError(ValueError):
    """A loop that cannot be found, loaded or configured, or a set point it refuses."""


@dataclass(frozen=True)
class LoopState:
    """What a loop beside the motors measures of its own robot at one instant.

    ``x, y, phi``: pose in the world frame [m, m, rad]; ``v, w``: forward speed of the
    axle midpoint [m/s] and yaw rate [rad/s]; ``omega_right, omega_left``: wheel
    speeds [rad/s].
    """

    x: float
    y: float
    phi: float
    v: float
    w: float
    omega_right: float
    omega_left: float


class RobotLoop(abc.ABC):
    """A control loop beside one robot's motors, stepped every ``period_s``.

    Subclasses set :attr:`COMMAND_FIELDS` (the named floats of one set point, in the
    order of the command record after its stamp ``t``) and :attr:`PARAMETERS`, and
    implement the three abstract methods. A loop is built from ``config``, a mapping
    that holds every name of :attr:`PARAMETERS` (the node declares them as ROS
    parameters ``robot_loop.<name>``), from the robot's wheel radius ``r`` and half
    axle ``b`` [m], which a real robot's loop knows too, and from ``period_s`` [s],
    the time between two calls of :meth:`torques` (or :meth:`brake`): the physics
    substep, over which each answer is held.

    Raises
    ------
    RobotLoopError
        If ``config`` lacks a parameter, or ``r``, ``b`` or ``period_s`` is not a
        finite number > 0.
    """

    #: Names of a set point's values (after its stamp ``t``).
    COMMAND_FIELDS: tuple[str, ...] = ()
    #: ``{name: (default, description)}`` of the loop's own parameters; the type
    #: of the default is the parameter's type.
    PARAMETERS: dict = {}

    def __init__(self, config, r, b, period_s):
        missing = [name for name in self.PARAMETERS if name not in config]
        if missing:
            raise RobotLoopError(f'{type(self).__name__}: missing parameters {missing}')
        for name, value in (('r', r), ('b', b), ('period_s', period_s)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise RobotLoopError(f'{type(self).__name__}: {name} must be a finite number '
                                     f'> 0, got {value!r}')
        self.config = {name: config[name] for name in self.PARAMETERS}
        self.r = r
        self.b = b
        self.period_s = period_s

    @abc.abstractmethod
    def set_command(self, t, values):
        """Take the set point ``values`` (in :attr:`COMMAND_FIELDS` order) that holds
        from trial time ``t`` [s]; raise :class:`RobotLoopError` to refuse it."""

    @abc.abstractmethod
    def torques(self, t, state):
        """``(tau_right, tau_left)`` [N m] for the substep that starts at trial time
        ``t`` [s], from the robot's own :class:`LoopState` and the latest set point;
        called once per substep, in order, so a loop may advance its own state
        (an integrator, an estimate) by :attr:`period_s` here."""

    @abc.abstractmethod
    def brake(self, t, state):
        """``(tau_right, tau_left)`` that bring ``v`` and ``w`` to zero from the
        robot's own state: what the loop applies once its set point is stale."""

    def internals(self):
        """``{name: float}`` the loop wants published and recorded, as they are now
        (default: none); the same names at every call."""
        return {}


def loop_names():
    """The names of every robot-side loop installed, sorted."""
    return sorted(ep.name for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP))


def load_robot_loop(name):
    """The :class:`RobotLoop` subclass registered as ``name``.

    Raises
    ------
    RobotLoopError
        If no installed package registers ``name``, or what it names is not a
        RobotLoop.
    """
    found = [ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
             if ep.name == name]
    if not found:
        raise RobotLoopError(f'no robot loop named {name!r} is installed '
                             f'(installed: {", ".join(loop_names()) or "none"})')
    try:
        cls = found[0].load()
    except (ImportError, AttributeError) as err:
        raise RobotLoopError(f'robot loop {name!r} ({found[0].value}) cannot be loaded: '
                             f'{err}') from None
    if not (isinstance(cls, type) and issubclass(cls, RobotLoop)):
        raise RobotLoopError(f'robot loop {name!r} ({found[0].value}) is not a RobotLoop')
    return cls
