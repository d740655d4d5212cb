"""The simulated robot's frames on ``/tf`` and ``/tf_static``: :class:`RobotFrames`.

What robot_state_publisher would publish from the URDF (:mod:`robot_sim_node.urdf`)
and the joint states, and a localisation its ``map -> base_link``: with every
odometry, ``map -> <ns>/base_link`` (the odometry's pose and stamp) and each wheel
``<ns>/base_link -> <ns>/<wheel>`` turned by its angle; once, latched, the caster
fixed to the base. A robot of the project's plants has no other publisher of these
frames; a real robot's stack owns its own (docs/real_robot.md).
"""

from tf2_msgs.msg import TFMessage

from formation_common import codecs, names
from formation_common.qos import TF_STATIC_QOS, tf_qos
from robot_sim_node.urdf import fixed_frames, wheel_frames


class RobotFrames:
    """Publishers of one robot's transforms, created by ``node`` (a ProjectNode) in
    ``namespace`` for a robot of :class:`robot_sim_node.physics.PhysicalParams`
    ``params``, in time ``mode`` (:func:`formation_common.qos.tf_qos`)."""

    def __init__(self, node, namespace, params, mode):
        self._namespace = namespace
        self._tf = node.publisher(TFMessage, names.TF.name, tf_qos(mode))
        self._static = node.publisher(TFMessage, names.TF_STATIC.name, TF_STATIC_QOS)
        self._wheels = [(link, origin) for _, link, origin in wheel_frames(params)]
        self._fixed = fixed_frames(params)

    def publish_static(self, stamp):
        """``/tf_static`` (latched: once per activation is enough), stamped ``stamp``."""
        self._static.publish(codecs.static_transforms_msg(stamp, self._namespace, self._fixed))

    def publish(self, stamp, x, y, yaw, wheel_angles):
        """``/tf`` of the pose ``x, y, yaw`` and the wheel angles ``(right, left)``
        [rad], stamped ``stamp`` (the odometry's)."""
        self._tf.publish(codecs.transforms_msg(stamp, self._namespace, x, y, yaw, [
            (link, origin, angle) for (link, origin), angle in zip(self._wheels, wheel_angles)]))
