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

The module imports neither rclpy nor message types.
"""

import math

from formation_loops.robot_loop import RobotLoop, RobotLoopError

#: The name this loop is registered under (entry-point group
#: :data:`formation_loops.robot_loop.ENTRY_POINT_GROUP`).
NAME = 'wheel_speed_pi'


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
        self._integral = [0.0, 0.0]
        # (t, errors, integrating) of the previous call: what the next one integrates.
        self._last = None

    def set_command(self, t, values):
        values = tuple(values)
        if len(values) != len(self.COMMAND_FIELDS):
            raise RobotLoopError(f'a set point is {self.COMMAND_FIELDS}, got {values!r}')
        v, w = values
        if not (math.isfinite(v) and math.isfinite(w)):
            raise RobotLoopError(f'non-finite set point (v, w) = ({v}, {w})')
        if abs(v) > self.config['max_v'] or abs(w) > self.config['max_w']:
            raise RobotLoopError(f'set point (v, w) = ({v:.6g} m/s, {w:.6g} rad/s) beyond '
                                 f"max_v = {self.config['max_v']:g} m/s or max_w = "
                                 f"{self.config['max_w']:g} rad/s")
        self._setpoints = ((v + self.b * w) / self.r, (v - self.b * w) / self.r)

    def torques(self, t, state):
        return self._pi(t, self._setpoints, state)

    def brake(self, t, state):
        """The loop with the set point zero: the drive stops the wheels itself."""
        return self._pi(t, (0.0, 0.0), state)

    def internals(self):
        return {'omega_set_right': self._setpoints[0], 'omega_set_left': self._setpoints[1],
                'integral_right': self._integral[0], 'integral_left': self._integral[1]}

    def _pi(self, t, setpoints, state):
        if self._last is not None:
            t_last, errors, integrating = self._last
            h = t - t_last
            for n in (0, 1):
                if integrating[n] and h > 0.0:
                    self._integral[n] = _clip(self._integral[n] + self._ki * errors[n] * h,
                                              self._limit)
        errors = (setpoints[0] - state.omega_right, setpoints[1] - state.omega_left)
        out = []
        integrating = []
        for e, integral in zip(errors, self._integral):
            raw = self._kp * e + integral
            tau = _clip(raw, self._limit)
            # Saturated with an error that pushes further: integrating would wind up.
            integrating.append(tau == raw or (raw > 0.0) != (e > 0.0))
            out.append(tau)
        self._last = (t, errors, integrating)
        return out[0], out[1]


def _clip(value, limit):
    return max(-limit, min(limit, value))
