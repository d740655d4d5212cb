"""The ``velocity`` output: the law's virtual controls as a body velocity set point,
within the limits a velocity-controlled robot takes.

A robot driven through diff_drive_controller closes its own velocity loop; the
controller then sends the kinematic layer's ``alpha_v`` [m/s] and ``alpha_w``
[rad/s] and the torque law (38) does not run on the robot. The set point is clamped
as diff_drive_controller's speed limiter does: first the acceleration (the change
since the previous set point over the time between them), then the velocity, each
symmetric, separately for the linear and the angular part. A limit of 0 means none.

The time between two set points is their stamp difference, but at least one
control period: in lockstep that is exactly the period (so the centralized
simulation and the nodes give the same bits), and in realtime a set point sent
again with the same stamp still moves by one period's worth.

The module imports neither rclpy nor message types.
"""

import math
from dataclasses import dataclass



class VelocityLimitError(ValueError):
    """A limit that is negative or not finite."""


@dataclass(frozen=True)
class VelocityLimits:
    """Symmetric limits of a velocity set point; 0 means none.

    Attributes
    ----------
    linear_velocity : float
        Largest ``|v|`` [m/s] (diff_drive_controller ``linear.x.max_velocity``).
    linear_acceleration : float
        Largest ``|dv/dt|`` [m/s^2] (``linear.x.max_acceleration``).
    angular_velocity : float
        Largest ``|w|`` [rad/s] (``angular.z.max_velocity``).
    angular_acceleration : float
        Largest ``|dw/dt|`` [rad/s^2] (``angular.z.max_acceleration``).
    """

    linear_velocity: float = 2.0
    linear_acceleration: float = 5.0
    angular_velocity: float = 6.0
    angular_acceleration: float = 60.0

    def __post_init__(self):
        for name in ('linear_velocity', 'linear_acceleration', 'angular_velocity',
                     'angular_acceleration'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise VelocityLimitError(f'{name} must be a finite number >= 0, got {value!r}')


class VelocityLimiter:
    """Clamps successive set points ``(v, w)`` to :class:`VelocityLimits`.

    Parameters
    ----------
    limits : VelocityLimits
    period : float
        The control period [s]: the shortest time counted between two set points.

    The first set point is limited against ``(0, 0)`` (the robot is taken to start
    at rest, as diff_drive_controller's limiter does).
    """

    def __init__(self, limits, period):
        self.limits = limits
        self._period = period
        self._last = None

    def limit(self, t, v, w):
        """The set point ``(v, w)`` of time ``t`` [s] within the limits."""
        if self._last is None:
            t_last, v_last, w_last = t - self._period, 0.0, 0.0
        else:
            t_last, v_last, w_last = self._last
        dt = max(t - t_last, self._period)
        lim = self.limits
        v = _clamp(_toward(v_last, v, lim.linear_acceleration * dt), lim.linear_velocity)
        w = _clamp(_toward(w_last, w, lim.angular_acceleration * dt), lim.angular_velocity)
        self._last = (t, v, w)
        return v, w

    def reset(self, t):
        """Take the set point at ``t`` to be ``(0, 0)``: the next one starts from rest."""
        self._last = (t, 0.0, 0.0)


def _toward(last, target, largest_change):
    """``target``, or as far towards it from ``last`` as ``largest_change`` allows."""
    if largest_change == 0 or abs(target - last) <= largest_change:
        return target
    return last + math.copysign(largest_change, target - last)


def _clamp(value, limit):
    return value if limit == 0 else max(-limit, min(limit, value))
