"""A node's loop beside the motors, loaded by name with its parameters declared:
:func:`declare_robot_loop`, for every node that hosts one (the project's dynamics
node, ``robot_side``)."""

from formation_common.parameters import Param, ParameterError, declare
from formation_loops.robot_loop import RobotLoopError, load_robot_loop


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
