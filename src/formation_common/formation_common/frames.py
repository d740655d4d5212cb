"""Heading <-> quaternion, as a planar robot's pose travels in ``nav_msgs/Odometry``.

Plain ``math``, no ROS: the centralized simulation hands its controllers the heading
through the same round trip the distributed controllers get from their odometry, so
both feed the law identical bits.
"""

import math

from formation_loops.kernel import kernel


@kernel
def yaw_to_quaternion(yaw):
    """Quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` [rad] about z (REP-103)."""
    half = 0.5 * yaw
    return 0.0, 0.0, math.sin(half), math.cos(half)


@kernel
def yaw_from_quaternion(x, y, z, w):
    """Yaw [rad] in [-pi, pi] of a quaternion, the z-y-x (yaw-pitch-roll) convention."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@kernel
def measured_yaw(yaw):
    """The yaw a controller reads back from its odometry for a true ``yaw``."""
    q = yaw_to_quaternion(yaw)
    return yaw_from_quaternion(q[0], q[1], q[2], q[3])
