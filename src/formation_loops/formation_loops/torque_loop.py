"""The torque law (38) beside the robot: the fast half of the law split at (38).

Section 7 of ``design/control_law.md``. Each control period the controller sends the
:class:`~formation_loops.torque_law.KinematicCommand` of instant ``t_k``
(``alpha_v, alpha_w, alpha_v_dot, alpha_w_dot, kappa, phi_e``); every loop step of
``h`` (one physics substep) for ``t`` in ``[t_k, t_k+1)`` this loop computes, with
the robot's own current ``v, w, phi``::

    alpha_v(t) = alpha_v(t_k) + alpha_v_dot(t_k) (t - t_k)     (first-order hold)
    alpha_w(t) = alpha_w(t_k) + alpha_w_dot(t_k) (t - t_k)
    tau        = (38) with alpha_v(t), alpha_w(t), the held rates, kappa(t_k), phi_e(t_k)
    Theta_hat += h Gamma Phi^T varpi_e

so the velocity loop, the fast one (time constant ~15 ms with L = 20), is closed on
a fresh state every ``h`` instead of once per network period. At ``t = t_k`` the
torque is bit for bit that of the single-rate law with the same estimate.

A command is a set point from a network-rate controller, and the loop bounds it
before it takes it: ``|alpha_v|``, ``|alpha_w|``, their rates and ``|kappa|`` within
``max_alpha_v`` and so on (defaults :data:`SET_POINT_BOUNDS`, each well above what the
law commands in the shipped scenarios); beyond, the command is refused and the loop
keeps the one it had (the dynamics node reports the refusal; in lockstep and in the
centralized simulation the period goes on under it).

A command that comes late (live, a controller starved of CPU) is extrapolated no
further than ``hold_s`` past its instant: beyond, the alphas stay where the hold
ended, so a rate that is only right near ``t_k`` is not carried on for the whole
gap. In lockstep and in the centralized simulation the next command always comes
within one control period, shorter than ``hold_s``.

The bound check (:func:`command_status`), the hold (:func:`held_alphas`) and the
loop's step (:func:`torque_loop_step`) are kernels (:mod:`formation_loops.kernel`):
the fast study engine calls them too.

Registered in the entry-point group ``formation_loops.robot_loops`` as
``formation_torque``; the dynamics node loads it by that name.
"""

import math

from formation_loops.kernel import kernel
from formation_loops.robot_loop import RobotLoop, RobotLoopError
from formation_loops.torque_law import law_torques, stopping_torques

_THETA_SIZE = 6

#: ``{parameter: (default, what it bounds, unit)}`` of the bounds of a command
#: (issue 13). What the law commands at most in the shipped scenarios, with the torque
#: loop at the robot (swap4_realtime and every other one with ``torque_loop.at:
#: robot``, centralized simulation, 2026-12-15): |alpha_v| 1.11 m/s, |alpha_w|
#: 6.24 rad/s, |alpha_v_dot| 1.77 m/s^2, |alpha_w_dot| 41.1 rad/s^2, |kappa| 17.2 per
#: component (docs/faults.md). The defaults are the divergence limits of a scenario
#: for the alphas (a set point the simulation would call diverged) and 24 to 58 times
#: the peaks for the rates and kappa (./scripts/bench peaks).
SET_POINT_BOUNDS = {
    'max_alpha_v': (20.0, 'alpha_v', 'm/s'),
    'max_alpha_w': (60.0, 'alpha_w', 'rad/s'),
    'max_alpha_v_dot': (100.0, 'alpha_v_dot', 'm/s^2'),
    'max_alpha_w_dot': (1000.0, 'alpha_w_dot', 'rad/s^2'),
    'max_kappa': (1000.0, 'kappa_x and kappa_y', ''),
}
#: What :func:`command_status` returns for a command with a non-finite value.
COMMAND_NOT_FINITE = -1


class FormationTorqueLoop(RobotLoop):
    """Torque law (38) and the update law of Theta_hat, one step per substep.

    Parameters (``config``)
    -----------------------
    L_diag : list of float
        Diagonal of ``L_i`` (2 entries > 0).
    gamma_diag : list of float
        Diagonal of ``Gamma_i`` (6 entries > 0).
    theta_hat0 : list of float
        Initial estimate Theta_hat (6 finite entries).
    hold_s : float
        Longest extrapolation of the first-order hold [s], > 0 (two control periods
        in the params files the runner writes).
    max_alpha_v, max_alpha_w, max_alpha_v_dot, max_alpha_w_dot, max_kappa : float
        Bounds of a command (> 0; :data:`SET_POINT_BOUNDS`): one whose value is beyond
        is refused.

    Before its first command, and when the node finds its command stale, the loop
    is asked to :meth:`brake`: ``B (-L varpi)`` on the robot's own ``v, w``
    (:func:`formation_loops.torque_law.stopping_torques`), with Theta_hat
    left as it is, since no law runs then.

    A step whose torque or estimate overflows (the adaptive law has no bound on
    Theta_hat: live, a kinematic command computed from inconsistent information once
    spun a robot up until ``w^2`` drove it to infinity within one period) brakes
    instead, restarts Theta_hat from ``theta_hat0`` and counts it
    (``estimate_restarts`` in :meth:`internals`), rather than handing the physics a
    torque it cannot integrate.
    """

    COMMAND_FIELDS = ('alpha_v', 'alpha_w', 'alpha_v_dot', 'alpha_w_dot', 'kappa_x', 'kappa_y',
                      'phi_e')
    PARAMETERS = {
        'L_diag': ([20.0, 20.0], 'diagonal of L_i'),
        'gamma_diag': ([2.0] * _THETA_SIZE, 'diagonal of Gamma_i'),
        'theta_hat0': ([0.0] * _THETA_SIZE, 'initial estimate of Theta'),
        'hold_s': (0.04, 'longest extrapolation of the first-order hold of a command [s]'),
        **{name: (default, f'a command with |{what}| beyond this is refused [{unit}]'
                  if unit else f'a command with |{what}| beyond this is refused')
           for name, (default, what, unit) in SET_POINT_BOUNDS.items()},
    }

    def __init__(self, config, r, b, period_s):
        super().__init__(config, r, b, period_s)
        self._l_diag = _numbers(self.config['L_diag'], 'L_diag', 2, positive=True)
        self._gamma = _numbers(self.config['gamma_diag'], 'gamma_diag', _THETA_SIZE,
                               positive=True)
        self.theta_hat = _numbers(self.config['theta_hat0'], 'theta_hat0', _THETA_SIZE)
        self._theta_hat0 = self.theta_hat
        (self._hold,) = _numbers((self.config['hold_s'],), 'hold_s', 1, positive=True)
        self._bounds = _numbers([self.config[name] for name in SET_POINT_BOUNDS],
                                ', '.join(SET_POINT_BOUNDS), len(SET_POINT_BOUNDS),
                                positive=True)
        self._t_k = None
        self._command = None
        self.estimate_restarts = 0

    def set_command(self, t, values):
        """Hold the kinematic command ``values`` (:attr:`COMMAND_FIELDS`) of instant ``t``.

        Raises
        ------
        RobotLoopError
            For a wrong number of values, a non-finite one or one beyond its bound;
            the loop then keeps the command it had.
        """
        values = tuple(values)
        if len(values) != len(self.COMMAND_FIELDS):
            raise RobotLoopError(f'a command has {len(self.COMMAND_FIELDS)} values '
                                 f'({", ".join(self.COMMAND_FIELDS)}), got {len(values)}')
        status, size = command_status(t, values, self._bounds)
        if status == COMMAND_NOT_FINITE:
            raise RobotLoopError(f'non-finite command at t = {t}: {values}')
        if status:
            name, (_, what, unit) = list(SET_POINT_BOUNDS.items())[status - 1]
            raise RobotLoopError(f'command at t = {t:.3f} s: |{what}| = {size:.6g}'
                                 f'{" " + unit if unit else ""} is beyond {name} = '
                                 f'{self._bounds[status - 1]:g}')
        self._t_k = t
        self._command = values

    def velocities(self, t):
        """``(alpha_v, alpha_w)`` at ``t`` [m/s, rad/s], held to first order from the
        latest command (no further than ``hold_s``): the set point a velocity-
        controlled robot tracks with its own loop.

        Raises
        ------
        RobotLoopError
            Before the first command.
        """
        return held_alphas(self._held(), self._t_k, self._hold, t)

    def torques(self, t, state):
        """(38) at ``t`` on ``state`` with the alphas held to first order; then
        Theta_hat advances by one step (:func:`torque_loop_step`).

        Raises
        ------
        RobotLoopError
            Before the first command.
        """
        restarted, tau_right, tau_left, self.theta_hat = torque_loop_step(
            self._held(), self._t_k, self._hold, t, state.v, state.w, state.phi,
            self._l_diag, self._gamma, self.r, self.b, self.theta_hat, self.period_s,
            self._theta_hat0)
        self.estimate_restarts += restarted
        return tau_right, tau_left

    def _held(self):
        """The command held, in :attr:`COMMAND_FIELDS` order; RobotLoopError before any."""
        if self._command is None:
            raise RobotLoopError('no command yet: brake instead')
        return self._command

    def brake(self, t, state):
        """``B (-L varpi)``: v and w to zero, Theta_hat frozen."""
        return stopping_torques(state.v, state.w, self._l_diag, self.r, self.b)

    def internals(self):
        """The estimate Theta_hat (``theta_hat_0`` ... ``theta_hat_5``) and how often
        it was restarted (``estimate_restarts``)."""
        return {**{f'theta_hat_{n}': value for n, value in enumerate(self.theta_hat)},
                'estimate_restarts': float(self.estimate_restarts)}


@kernel
def command_status(t, values, bounds):
    """Kernel: ``(status, size)`` of the bound check of the command ``values`` (the 7
    of :attr:`FormationTorqueLoop.COMMAND_FIELDS`) of instant ``t``. ``status`` is 0
    if it is accepted, :data:`COMMAND_NOT_FINITE` if ``t`` or a value is not finite,
    else ``n >= 1``: the ``n``-th of ``bounds`` (the 5 of :data:`SET_POINT_BOUNDS`, in
    order) is the first exceeded, by ``size`` (``|alpha_v|``, ..., the larger
    ``|kappa|``; 0.0 unless refused by a bound)."""
    if not math.isfinite(t):
        return COMMAND_NOT_FINITE, 0.0
    for n in range(7):
        if not math.isfinite(values[n]):
            return COMMAND_NOT_FINITE, 0.0
    bounded = (abs(values[0]), abs(values[1]), abs(values[2]), abs(values[3]),
               max(abs(values[4]), abs(values[5])))
    for n in range(5):
        if bounded[n] > bounds[n]:
            return n + 1, bounded[n]
    return 0, 0.0


@kernel
def held_alphas(command, t_k, hold_s, t):
    """Kernel: ``(alpha_v, alpha_w)`` at ``t`` of the ``command`` (COMMAND_FIELDS
    order) of instant ``t_k``, held to first order no further than ``hold_s``."""
    since = min(t - t_k, hold_s)
    return command[0] + command[2] * since, command[1] + command[3] * since


@kernel
def torque_loop_step(command, t_k, hold_s, t, v, w, phi, l_diag, gamma_diag, r, b,
                     theta_hat, h, theta_hat0):
    """Kernel: one step of :meth:`FormationTorqueLoop.torques`, ``(restarted,
    tau_right, tau_left, theta_hat)``.

    (38) (:func:`~formation_loops.torque_law.law_torques`) at ``t`` on the robot's
    ``v, w, phi`` with the alphas of ``command`` (of instant ``t_k``) held by
    :func:`held_alphas`, and ``theta_hat`` (6) advanced by ``h`` along its update
    law. If a torque or the new estimate is not finite: ``restarted`` is True, the
    torques are :func:`~formation_loops.torque_law.stopping_torques` and the estimate
    is ``theta_hat0`` (6).
    """
    alpha_v, alpha_w = held_alphas(command, t_k, hold_s, t)
    held = (alpha_v, alpha_w, command[2], command[3], command[4], command[5], command[6])
    tau_right, tau_left, rate, _ = law_torques(v, w, phi, held, l_diag, gamma_diag, r, b,
                                               theta_hat)
    advanced = (theta_hat[0] + h * rate[0], theta_hat[1] + h * rate[1],
                theta_hat[2] + h * rate[2], theta_hat[3] + h * rate[3],
                theta_hat[4] + h * rate[4], theta_hat[5] + h * rate[5])
    finite = math.isfinite(tau_right) and math.isfinite(tau_left)
    for n in range(_THETA_SIZE):
        finite = finite and math.isfinite(advanced[n])
    if finite:
        return False, tau_right, tau_left, advanced
    tau_right, tau_left = stopping_torques(v, w, l_diag, r, b)
    return True, tau_right, tau_left, (theta_hat0[0], theta_hat0[1], theta_hat0[2],
                                       theta_hat0[3], theta_hat0[4], theta_hat0[5])


def command_values(command):
    """A :class:`~formation_loops.torque_law.KinematicCommand` as the values of
    :attr:`FormationTorqueLoop.COMMAND_FIELDS`, in their order."""
    return (command.alpha_v, command.alpha_w, command.alpha_v_dot, command.alpha_w_dot,
            *command.kappa, command.phi_e)


def _numbers(value, name, size, positive=False):
    values = tuple(value)
    if len(values) != size or not all(
            isinstance(v, (int, float)) and math.isfinite(v) and (v > 0 or not positive)
            for v in values):
        what = 'finite numbers > 0' if positive else 'finite numbers'
        raise RobotLoopError(f'{name} must be {size} {what}, got {value!r}')
    return tuple(float(v) for v in values)
