"""A velocity-controlled robot's own loop: a PI wheel-speed loop per wheel, as in a
motor driver under ros2_control's diff_drive_controller.

The set point is the body velocity ``(v, w)`` (what ``cmd_vel`` carries); it becomes
the wheel speed set points ``(v + b w) / r`` (right, wheel 1) and ``(v - b w) / r``
(left), and each wheel's torque is ``kp e + I``, ``e`` the wheel speed error, ``I``
the integral term, limited to ``+-torque_limit_nm``.

Anti-windup is conditional integration (clamping): the integral term holds while
the wheel's torque is at its limit and the error would drive it further, and the
term itself never leaves ``+-torque_limit_nm``. So a step the motor cannot follow
does not charge the integrator, and the robot does not overshoot once the limit
releases it. The integral is advanced by forward Euler: each call adds the previous
call's error times the time since it (the loop runs once per integration substep,
so that time is the substep).

The default gains are for the project's robot (``scenarios/*.yaml``: wheel inertia
``Mbar`` about 0.37-0.39 kg m^2 per wheel, wheel damping 5 N m s): ``ki / kp``
(13 rad/s) places the PI zero near the damped wheel's own pole (``d / Mbar``,
13-14 rad/s), so the closed loop is close to first order with the bandwidth
``kp / Mbar``, about 100 rad/s: much faster than the formation law changes its set
point, and well inside the 1 kHz loop rate. On the true physics a step to
(0.5 m/s, 0.8 rad/s) is within 1 % after 0.17 s, without overshoot (the rest of
the pole-zero pair settles slowly); the 150 N m limit lets a wheel hold the
6 rad/s yaw rates the law asks for in the swap scenario.

A set point comes from a network-rate controller, and the loop bounds it before it
takes it: ``|v|`` within ``max_v`` and ``|w|`` within ``max_w`` (20 m/s and 60 rad/s
by default, the divergence limits of a scenario: ten times the 2 m/s and 6 rad/s the
controller's velocity output lets through by default). Beyond, the set point is
refused and the loop keeps the one it had.

The set point's check and conversion (:func:`set_point_status`,
:func:`wheel_speed_set_points`) and the loop's step (:func:`pi_step`) are kernels
(:mod:`formation_loops.kernel`): the fast study engine calls them too.

The module imports neither rclpy nor message types.
"""

import math

from formation_loops.kernel import kernel
from formation_loops.robot_loop import RobotLoop, RobotLoopError

#: The name this loop is registered under (entry-point group
#: :data:`formation_loops.robot_loop.ENTRY_POINT_GROUP`).
NAME = 'wheel_speed_pi'
#: The state of :func:`pi_step` before its first call: ``(has_last, t_last,
#: error_right, error_left, integrating_right, integrating_left, integral_right,
#: integral_left)``, flags as 1.0 / 0.0.
PI_REST = (0.0,) * 8
#: What :func:`set_point_status` returns for a non-finite and for a too large set point.
SET_POINT_NOT_FINITE, SET_POINT_BEYOND = 1, 2


class WheelSpeedPI(RobotLoop):
    """PI wheel-speed loop with anti-windup; set point ``(v [m/s], w [rad/s])``."""

    COMMAND_FIELDS = ('v', 'w')
    PARAMETERS = {
        'kp': (40.0, 'proportional gain per wheel [N m s/rad]'),
        'ki': (520.0, 'integral gain per wheel [N m/rad]'),
        'torque_limit_nm': (150.0, 'largest torque the loop asks of one wheel [N m]'),
        'max_v': (20.0, 'a set point with |v| beyond this is refused [m/s]'),
        'max_w': (60.0, 'a set point with |w| beyond this is refused [rad/s]'),
    }

    def __init__(self, config, r, b, period_s):
        super().__init__(config, r, b, period_s)
        for name, value in self.config.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise RobotLoopError(f'{name} must be a finite number > 0, got {value!r}')
        self._kp = float(self.config['kp'])
        self._ki = float(self.config['ki'])
        self._limit = float(self.config['torque_limit_nm'])
        self._setpoints = (0.0, 0.0)
        # What the next call integrates, and the integrals (PI_REST).
        self._state = PI_REST

    def set_command(self, t, values):
        values = tuple(values)
        if len(values) != len(self.COMMAND_FIELDS):
            raise RobotLoopError(f'a set point is {self.COMMAND_FIELDS}, got {values!r}')
        v, w = values
        status = set_point_status(v, w, self.config['max_v'], self.config['max_w'])
        if status == SET_POINT_NOT_FINITE:
            raise RobotLoopError(f'non-finite set point (v, w) = ({v}, {w})')
        if status == SET_POINT_BEYOND:
            raise RobotLoopError(f'set point (v, w) = ({v:.6g} m/s, {w:.6g} rad/s) beyond '
                                 f"max_v = {self.config['max_v']:g} m/s or max_w = "
                                 f"{self.config['max_w']:g} rad/s")
        self._setpoints = wheel_speed_set_points(self.r, self.b, v, w)

    def torques(self, t, state):
        return self._pi(t, self._setpoints, state)

    def brake(self, t, state):
        """The loop with the set point zero: the drive stops the wheels itself."""
        return self._pi(t, (0.0, 0.0), state)

    def internals(self):
        return {'omega_set_right': self._setpoints[0], 'omega_set_left': self._setpoints[1],
                'integral_right': self._state[6], 'integral_left': self._state[7]}

    def _pi(self, t, setpoints, state):
        tau_right, tau_left, self._state = pi_step(
            self._kp, self._ki, self._limit, setpoints, t, state.omega_right,
            state.omega_left, self._state)
        return tau_right, tau_left


@kernel
def set_point_status(v, w, max_v, max_w):
    """Kernel: 0 if the set point ``(v, w)`` is taken, :data:`SET_POINT_NOT_FINITE`
    or :data:`SET_POINT_BEYOND` (``|v| > max_v`` or ``|w| > max_w``) if refused."""
    if not (math.isfinite(v) and math.isfinite(w)):
        return SET_POINT_NOT_FINITE
    if abs(v) > max_v or abs(w) > max_w:
        return SET_POINT_BEYOND
    return 0


@kernel
def wheel_speed_set_points(r, b, v, w):
    """Kernel: the wheel speed set points ``((v + b w) / r, (v - b w) / r)`` [rad/s]
    (right, left) of the body velocity ``(v, w)``, with wheel radius ``r`` and half
    axle ``b`` [m]."""
    return (v + b * w) / r, (v - b * w) / r


@kernel
def pi_step(kp, ki, limit, setpoints, t, omega_right, omega_left, state):
    """Kernel: one call of the loop at ``t`` [s], ``(tau_right, tau_left, state)``.

    ``setpoints`` are the wheel speed set points (right, left) [rad/s],
    ``omega_right, omega_left`` the measured wheel speeds, ``kp, ki, limit`` the
    gains and ``torque_limit_nm``; ``state`` is the previous call's (:data:`PI_REST`
    before the first), and the state returned is this call's.
    """
    integral_right, integral_left = state[6], state[7]
    if state[0] != 0.0:
        h = t - state[1]
        if state[4] != 0.0 and h > 0.0:
            integral_right = _clip(integral_right + ki * state[2] * h, limit)
        if state[5] != 0.0 and h > 0.0:
            integral_left = _clip(integral_left + ki * state[3] * h, limit)
    error_right = setpoints[0] - omega_right
    error_left = setpoints[1] - omega_left
    tau_right, integrating_right = _pi_wheel(kp, limit, error_right, integral_right)
    tau_left, integrating_left = _pi_wheel(kp, limit, error_left, integral_left)
    return tau_right, tau_left, (1.0, t, error_right, error_left, integrating_right,
                                 integrating_left, integral_right, integral_left)


@kernel
def _pi_wheel(kp, limit, error, integral):
    """Kernel: one wheel's torque and whether its integral may integrate (1.0 / 0.0)."""
    raw = kp * error + integral
    tau = _clip(raw, limit)
    # Saturated with an error that pushes further: integrating would wind up.
    if tau == raw or (raw > 0.0) != (error > 0.0):
        return tau, 1.0
    return tau, 0.0


@kernel
def _clip(value, limit):
    """Kernel: ``value`` within ``+-limit``."""
    return max(-limit, min(limit, value))
