"""``/tf`` in a bag, from each robot's odometry: :class:`OdometryTf`.

RViz and Foxglove place a robot by the transform tree, not by its odometry. The
trial has no live ``/tf`` (tf2_msgs is not among the venv's wheels, so no node can
publish it), so the recorder writes one ``tf2_msgs/msg/TFMessage`` into the bag for
every odometry message it records: the pose of the odometry's ``child_frame_id``
(``robot_<id>/base_link``) in its ``header.frame_id`` (``map``, the world frame of
:mod:`formation_common.names`), with the odometry's own stamp, at the odometry's
receive time. The frames are those the odometry carries, so the tree says exactly
what the odometry says.

Both types are rosbags' own (its Jazzy type store), so this works without
tf2_msgs installed; nothing here imports rclpy or ROS message types.
"""

from rosbags.typesys import Stores, get_typestore

from formation_common import names
from formation_tools.bag import QosSettings

#: The QoS ``/tf`` is offered with on a ROS system (tf2_ros's TransformBroadcaster).
TF_QOS = QosSettings('reliable', 'volatile', 100)


class OdometryTf:
    """Turns serialized ``nav_msgs/msg/Odometry`` into serialized ``/tf`` messages."""

    def __init__(self):
        self._store = get_typestore(Stores.ROS2_JAZZY)
        types = self._store.types
        self._tf_message = types[names.TF.type]
        self._stamped = types['geometry_msgs/msg/TransformStamped']
        self._transform = types['geometry_msgs/msg/Transform']
        self._vector = types['geometry_msgs/msg/Vector3']

    def add_topic(self, writer):
        """Declare ``/tf`` on the :class:`formation_tools.bag.BagWriter` ``writer``
        (a no-op once declared)."""
        writer.add_topic(names.TF.name, names.TF.type, [TF_QOS])

    def tf_message(self, odometry_cdr):
        """The serialized ``TFMessage`` of one serialized ``Odometry``.

        Raises
        ------
        ValueError
            For bytes that are not an Odometry message.
        """
        try:
            odom = self._store.deserialize_cdr(odometry_cdr, names.ODOM.type)
        except Exception as err:  # noqa: BLE001 - the deserializer fails anywhere on bad bytes
            raise ValueError(f'not a {names.ODOM.type}: {type(err).__name__}: {err}') from None
        pose = odom.pose.pose
        position = pose.position
        transform = self._stamped(
            header=odom.header, child_frame_id=odom.child_frame_id,
            transform=self._transform(
                translation=self._vector(x=position.x, y=position.y, z=position.z),
                rotation=pose.orientation))
        return self._store.serialize_cdr(self._tf_message(transforms=[transform]),
                                         names.TF.type)
