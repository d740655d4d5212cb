"""The QoS profiles of the project's topics."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Every topic that takes part in the lockstep exchange: nothing may be lost, a
#: receiver that is briefly behind must still get every period, and one whose
#: subscription matched a moment after the first message (discovery at start-up)
#: still gets it (transient local): otherwise the exchange waits forever. /clock
#: uses it too; rclpy's own time source subscribes volatile, which it also serves.
EXCHANGE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: A realtime subscriber for which only the newest sample matters (a controller's own
#: odometry, which each triggers a run of the law): with a depth of one, samples that
#: queue up while the process is starved of CPU are replaced rather than worked
#: through one by one, each older than the last. It matches every EXCHANGE_QOS
#: publisher (depth is the reader's own).
LATEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: A latched state (a robot's stop, the e-stop): only the newest value matters, it is
#: delivered reliably and kept for a subscriber that joins later (transient local, as
#: ROS 2 latches ``/tf_static``). The monitor and the e-stop tool publish with it, and
#: a dynamics node takes its own stop with it. That is the profile of LATEST_QOS.
STOP_QOS = LATEST_QOS

#: What ``/e_stop`` is listened to with: volatile, so that every reliable publisher
#: matches, also one that does not latch (``ros2 topic pub`` offers volatile unless
#: told otherwise). A transient-local reader does not match a volatile writer, and
#: the project's subscriptions leave out the QoS-mismatch report, so an e-stop sent
#: that way would be dropped unseen. A node listens from *configure* on, long before a
#: trial's time starts, so it has no history to miss.
E_STOP_LISTEN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE)
