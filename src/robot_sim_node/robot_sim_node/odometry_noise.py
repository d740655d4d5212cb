"""Seeded measurement noise on a simulated robot's odometry.

What is noisy: the pose and twist the dynamics node publishes on ``odom``, each
sample independently: ``x`` and ``y`` each with ``position_std_m``, the heading
with ``heading_std_rad``, ``v`` with ``speed_std_mps`` and ``w`` with
``yaw_rate_std_radps`` (zero-mean Gaussian, no bias, no correlation in time). What
is not: the physics (the true state integrates on, untouched), the wheel speeds and
torques on ``joint_states``, and the robot's own velocity loop (it reads the true
wheel speeds, as a drive reads its encoders).

Whoever reads ``odom`` reads the measurement: the robot's controller, the range
relay (so the radio's range decision and the states neighbours hear are measured
ones too), and the trial runner and recorder, whose figures then carry the noise.

The draws come from one generator per robot, seeded with ``(seed, robot_id)``, in a
fixed order per sample, so a lockstep trial with noise is repeatable to the bit.
With every deviation 0 nothing is drawn and every value passes unchanged.

The module imports neither rclpy nor message types.
"""

import math
import random


class NoiseError(ValueError):
    """A standard deviation that is negative or not finite."""


class OdometryNoise:
    """Zero-mean Gaussian noise on one robot's odometry samples.

    Parameters
    ----------
    position_std_m, heading_std_rad, speed_std_mps, yaw_rate_std_radps : float
        Standard deviations (>= 0) of x and y [m], of the heading [rad], of ``v``
        [m/s] and of ``w`` [rad/s].
    seed, robot_id : int
        Together they seed the generator: robots of one trial draw independently.
    """

    def __init__(self, position_std_m, heading_std_rad, speed_std_mps, yaw_rate_std_radps,
                 seed, robot_id):
        stds = (position_std_m, position_std_m, heading_std_rad, speed_std_mps,
                yaw_rate_std_radps)
        for value in stds:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise NoiseError(f'a standard deviation must be finite and >= 0, got {value!r}')
        self._stds = tuple(float(s) for s in stds)
        # A string seed is hashed with SHA-512, the same in every process and run.
        self._random = random.Random(f'odometry-noise {seed} {robot_id}')

    @property
    def enabled(self):
        """bool: Whether any deviation is non-zero."""
        return any(self._stds)

    def measure(self, x, y, phi, v, w):
        """``(x, y, phi, v, w)`` as the odometry reports them."""
        if not self.enabled:
            return x, y, phi, v, w
        gauss = self._random.gauss
        return tuple(value + gauss(0.0, std) if std else value
                     for value, std in zip((x, y, phi, v, w), self._stds))
