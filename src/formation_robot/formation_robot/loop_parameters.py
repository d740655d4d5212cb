"""A node's loop beside the motors, loaded by name with its parameters declared:
:func:`declare_robot_loop`, for every node that hosts one (the project's dynamics
node, ``robot_side``); and the parameters of the robot's own proximity stop
(:func:`proximity_parameters`, :func:`proximity_stop`)."""

from dataclasses import fields

from formation_common.parameters import Param, ParameterError, declare
from formation_loops.robot_loop import RobotLoopError, load_robot_loop
from formation_robot.proximity import ProximitySettings, ProximityStop

_PROXIMITY_HELP = {
    'margin_m': "the proximity stop engages inside a_ij plus this [m], plus the neighbour's "
                'speed times the age of its state and both speeds times reaction_s',
    'reaction_s': "the proximity stop's reaction time [s]",
    'release_m': 'the proximity stop releases this far beyond where it engages [m]',
    'forget_s': 'a neighbour not heard for this long is forgotten by the proximity stop [s]',
}


def declare_robot_loop(node, name, r, b, period_s, check=None):
    """The :class:`~formation_loops.robot_loop.RobotLoop` registered as ``name``, its
    ``PARAMETERS`` declared on ``node`` as ``robot_loop.<parameter>`` and its values
    taken from there, for a robot of wheel radius ``r`` and half axle ``b`` [m] stepped
    every ``period_s`` [s]. ``check``, if given, is called with the loop's class
    before anything is declared and returns why it will not do, or None.

    Raises
    ------
    formation_common.parameters.ParameterError
        If no such loop is installed, ``check`` refuses it, or it refuses its
        configuration.
    """
    try:
        cls = load_robot_loop(name)
    except RobotLoopError as err:
        raise ParameterError(str(err)) from None
    refused = check(cls) if check is not None else None
    if refused:
        raise ParameterError(refused)
    config = declare(node, [Param(f'robot_loop.{key}', default, text)
                            for key, (default, text) in cls.PARAMETERS.items()])
    try:
        return cls({key.split('.', 1)[1]: value for key, value in config.items()},
                   r, b, period_s)
    except RobotLoopError as err:
        raise ParameterError(str(err)) from None


def proximity_parameters():
    """The ``proximity.*`` parameters of a node that holds a :class:`ProximityStop`."""
    return [Param(f'proximity.{f.name}', f.default, _PROXIMITY_HELP[f.name], low=0.0)
            for f in fields(ProximitySettings)]


def proximity_stop(p):
    """The :class:`ProximityStop` of the declared parameters ``p`` (``pairs.ids``,
    ``pairs.a_m`` and ``proximity.*``).

    Raises
    ------
    ParameterError
        When pairs.ids and pairs.a_m do not pair up.
    """
    ids = [int(j) for j in p['pairs.ids'] if j != -1]
    if ids and len(ids) != len(p['pairs.a_m']):
        raise ParameterError('pairs.ids and pairs.a_m must have the same length')
    settings = ProximitySettings(**{f.name: p[f'proximity.{f.name}'] for f in fields(ProximitySettings)})
    return ProximityStop(dict(zip(ids, p['pairs.a_m'])), settings)
