"""How a scenario realizes the law: where the torque loop runs, and whether neighbours
are predicted to the instant of use (section 7 of ``design/control_law.md``).

The scenario keys::

    torque_loop: {at: controller, period_s: 0.001}   # optional, this default
    neighbour_prediction: false                     # optional, this default

``at: controller`` is the single-rate law: the controller computes the torques (38)
once per control period from its state and the physics holds them. ``at: robot``:
the controller sends the kinematic command (:mod:`formation_loops.torque_loop`)
each period, and the loop beside the robot computes (38) and the update of
Theta_hat every ``period_s`` on the robot's own state; ``control_period_s`` must be
a whole number of ``period_s``, and the physics takes one RK4 substep of
``period_s`` per loop step. ``neighbour_prediction: true`` advances each neighbour's
state and broadcast terms from their stamp to the instant of use
(:mod:`formation_controller.prediction`); it changes nothing where the information
is fresh.
"""

from dataclasses import dataclass

from formation_controller.config_fields import (
    ScenarioError, check_keys, describe, expect_mapping, expect_number)
from formation_loops.torque_loop import SET_POINT_BOUNDS

#: Where the torque law (38) and the update law run: in the controller once per
#: control period (the single-rate law), or beside the robot every loop period.
TORQUE_LOOP_SITES = ('controller', 'robot')
#: The robot-side loop (entry-point name) that ``at: robot`` runs.
ROBOT_LOOP_NAME = 'formation_torque'
_TORQUE_LOOP_KEYS = ('at', 'period_s')
# Relative slack when asking whether one period is a whole number of another.
_WHOLE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class TorqueLoop:
    """Where the torque loop runs.

    Attributes
    ----------
    at : {'controller', 'robot'}
        ``controller``: the controller computes the torques once per control period
        and the physics holds them (the single-rate law). ``robot``: the controller
        sends the kinematic command and the loop beside the robot computes the
        torques every ``period_s`` on the robot's own state.
    period_s : float
        Period of the robot-side loop [s]; with ``at: robot`` it is also the RK4
        substep of the physics (one loop step per substep).
    """

    at: str = 'controller'
    period_s: float = 0.001

    @property
    def at_robot(self):
        """bool: Whether the torque loop runs beside the robot."""
        return self.at == 'robot'

    def substeps(self, control_period_s):
        """Loop steps (and RK4 substeps) per control period, ``at: robot``."""
        return round(control_period_s / self.period_s)


def parse_torque_loop(value, control_period_s, integration_step_s):
    """The ``torque_loop`` block, checked against the scenario's timing.

    Raises
    ------
    ScenarioError
        For an unknown key or site, a period that is not positive, or, ``at:
        robot``, a control period that is not a whole number of loop periods or a
        loop period longer than ``integration_step_s`` (one RK4 substep per loop
        step, so the loop period is the integration step).
    """
    block = expect_mapping(value, 'torque_loop')
    check_keys(block, 'torque_loop', (), _TORQUE_LOOP_KEYS)
    at = block.get('at', 'controller')
    if at not in TORQUE_LOOP_SITES:
        raise ScenarioError(f'torque_loop.at: must be one of {", ".join(TORQUE_LOOP_SITES)}, '
                            f'got {describe(at)}')
    period = expect_number(block.get('period_s', TorqueLoop.period_s), 'torque_loop.period_s',
                           positive=True)
    if at == 'robot':
        ratio = control_period_s / period
        if round(ratio) < 1 or abs(ratio - round(ratio)) > _WHOLE_TOLERANCE * ratio:
            raise ScenarioError(
                f'torque_loop.period_s = {period:g} s: control_period_s = '
                f'{control_period_s:g} s must be a whole number of loop periods')
        if period > integration_step_s * (1.0 + _WHOLE_TOLERANCE):
            raise ScenarioError(
                f'torque_loop.period_s = {period:g} s is longer than integration_step_s = '
                f'{integration_step_s:g} s: at: robot the physics takes one RK4 substep per '
                'loop step')
    return TorqueLoop(at=at, period_s=period)


def parse_prediction(value):
    """The ``neighbour_prediction`` flag.

    Raises
    ------
    ScenarioError
        Unless it is true or false.
    """
    if not isinstance(value, bool):
        raise ScenarioError(f'neighbour_prediction: must be true or false, got {describe(value)}')
    return value


#: How many control periods a late command is extrapolated by the loop at most.
HOLD_PERIODS = 2


def loop_config(spec, gains, control_period_s):
    """The ``formation_torque`` loop's parameters for robot ``spec`` under ``gains``
    (its first-order hold reaching :data:`HOLD_PERIODS` control periods at most, the
    bounds of a command at their defaults), the same in the centralized simulation
    and in the params files."""
    return {'L_diag': list(gains.L_diag), 'gamma_diag': list(gains.gamma_diag),
            'theta_hat0': list(spec.theta_hat0), 'hold_s': HOLD_PERIODS * control_period_s,
            **{name: default for name, (default, _, _) in SET_POINT_BOUNDS.items()}}
