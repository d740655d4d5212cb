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

The limiter's step is a kernel (:func:`limit_set_point`, :mod:`formation_loops.kernel`),
which the fast study engine calls too.

The module imports neither rclpy nor message types.
"""

import math
from dataclasses import astuple, dataclass

from formation_loops.kernel import kernel

#: The state of :func:`limit_set_point` before the first set point: ``(has_last,
#: t_last, v_last, w_last)``, ``has_last`` 1.0 or 0.0.
LIMITER_REST = (0.0, 0.0, 0.0, 0.0)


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
        self._state = LIMITER_REST

    def limit(self, t, v, w):
        """The set point ``(v, w)`` of time ``t`` [s] within the limits."""
        v, w, self._state = limit_set_point(tuple(map(float, astuple(self.limits))),
                                            self._period, self._state, t, v, w)
        return v, w

    def reset(self, t):
        """Take the set point at ``t`` to be ``(0, 0)``: the next one starts from rest."""
        self._state = (1.0, t, 0.0, 0.0)


@kernel
def limit_set_point(limits, period, state, t, v, w):
    """Kernel: one :meth:`VelocityLimiter.limit`, ``(v, w, state)``.

    ``limits`` are the four of :class:`VelocityLimits` in their order
    (``linear_velocity, linear_acceleration, angular_velocity,
    angular_acceleration``), ``period`` the control period [s], ``state`` the
    previous call's (:data:`LIMITER_REST` before the first; after
    :meth:`VelocityLimiter.reset` at ``t_r``, ``(1.0, t_r, 0.0, 0.0)``), and the state
    returned is this call's.
    """
    if state[0] == 0.0:
        t_last, v_last, w_last = t - period, 0.0, 0.0
    else:
        t_last, v_last, w_last = state[1], state[2], state[3]
    dt = max(t - t_last, period)
    v = _clamp(_toward(v_last, v, limits[1] * dt), limits[0])
    w = _clamp(_toward(w_last, w, limits[3] * dt), limits[2])
    return v, w, (1.0, t, v, w)


@kernel
def _toward(last, target, largest_change):
    """``target``, or as far towards it from ``last`` as ``largest_change`` allows."""
    if largest_change == 0.0 or abs(target - last) <= largest_change:
        return target
    return last + math.copysign(largest_change, target - last)


@kernel
def _clamp(value, limit):
    """``value`` within ``+-limit``, or as it is for ``limit`` 0 (none)."""
    return value if limit == 0.0 else max(-limit, min(limit, value))
