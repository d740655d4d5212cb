"""The QoS profiles of the project's topics."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Every topic that takes part in the lockstep exchange: nothing may be lost, a
#: receiver that is briefly behind must still get every period, and one whose
#: subscription matched a moment after the first message (discovery at start-up)
#: still gets it (transient local): otherwise the exchange waits forever. /clock
#: uses it too; rclpy's own time source subscribes volatile, which it also serves.
#: A node of the exchange needs one message per topic and period and is never more
#: than two periods behind (each waits for the others); the depth is for the
#: readers outside it, the runner and the recorder, which may fall behind on a busy
#: machine: 100 messages are 2 s of a 50 Hz topic.
EXCHANGE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: A latched state (a robot's stop, the e-stop): only the newest value matters, it is
#: delivered reliably and kept for a subscriber that joins later (transient local, as
#: ROS 2 latches ``/tf_static``). The monitor and the e-stop tool publish with it, and
#: a dynamics node of a lockstep trial takes its own stop with it.
STOP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: A trial-long value a late joiner needs (the scenario, provenance, a robot's
#: description, the last picture of markers): the latched profile of STOP_QOS.
LATCHED_QOS = STOP_QOS

#: What ``/e_stop`` is listened to with: volatile, so that every reliable publisher
#: matches, also one that does not latch (``ros2 topic pub`` offers volatile unless
#: told otherwise). A transient-local reader does not match a volatile writer, and
#: the project's subscriptions leave out the QoS-mismatch report, so an e-stop sent
#: that way would be dropped unseen. A node listens from *configure* on, long before a
#: trial's time starts, so it has no history to miss.
E_STOP_LISTEN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE)

# Realtime is the mode that nodes which are not ours feed (a robot driver's odometry,
# a user's reference): there every subscription is volatile, so that a publisher with
# rclpy's default QoS (reliable, volatile, depth 10) matches; the project's own
# publishers stay transient local (a late subscriber still gets the last values), which
# a volatile reader matches too. A sensor-like input is best effort (REP-2003: a
# best-effort reader matches reliable and best-effort writers alike).

#: Realtime: odometry (a sensor), newest only: states that queue up while the process
#: is starved of CPU are replaced rather than worked through one by one, each older
#: than the last.
SENSOR_LATEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                               reliability=ReliabilityPolicy.BEST_EFFORT,
                               durability=DurabilityPolicy.VOLATILE)

#: Realtime: odometry for a node that follows every robot (relay, monitor, markers).
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)

#: Realtime: a command or a reference, of which the newest is what is used: the
#: profile of E_STOP_LISTEN_QOS (reliable, volatile, depth 1).
NEWEST_QOS = E_STOP_LISTEN_QOS

#: Realtime: the radio's records (several per period may be queued for one reader).
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

#: ``/diagnostics``, published and read in every state and mode: rclpy's default
#: profile, what diagnostic_aggregator and rqt_robot_monitor use.
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

#: Input roles: what a subscription is in realtime. Lockstep takes every input with
#: EXCHANGE_QOS: a closed, deterministic world of the project's own nodes, where
#: nothing may be lost.
REALTIME_INPUTS = {'sensor_latest': SENSOR_LATEST_QOS, 'sensor': SENSOR_QOS,
                   'newest': NEWEST_QOS, 'stream': STREAM_QOS, 'stop': E_STOP_LISTEN_QOS}


def input_qos(mode, role):
    """The QoS of a subscription of ``role`` (a key of :data:`REALTIME_INPUTS`) in
    time ``mode``; raises KeyError for an unknown role."""
    realtime = REALTIME_INPUTS[role]
    return realtime if mode == 'realtime' else (STOP_QOS if role == 'stop' else EXCHANGE_QOS)

#: ``/tf`` as tf2_ros's TransformBroadcaster offers it (REP-2003 does not name it; every
#: tf2 listener takes it): reliable, volatile, depth 100.
TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: ``/tf_static`` as tf2_ros's StaticTransformBroadcaster offers it: latched.
TF_STATIC_QOS = STOP_QOS


def tf_qos(mode):
    """What ``/tf`` is published and recorded with in time ``mode``: realtime as tf2
    offers it (:data:`TF_QOS`); lockstep, where nothing may be lost, with
    :data:`EXCHANGE_QOS`, so that a recorder whose reader matched a dynamics node's
    writer only after the first periods (discovery on a busy machine takes seconds)
    still gets them. A tf2 listener (volatile) matches either. Any other mode (a
    recorder not told its trial's) takes tf2's, which every /tf publisher matches."""
    return EXCHANGE_QOS if mode == 'lockstep' else TF_QOS
