"""``collision_monitor``: stops robots that come too close or fall silent, through a
path of its own that takes priority over every controller.

It watches every robot's odometry (``/robot_<id>/odom``) and knows nothing of the
control law; what it decides is :mod:`formation_safety.stops`. To stop robot i it
publishes True on ``/robot_<id>/safety_stop`` (``std_msgs/Bool``, latched:
:data:`formation_common.qos.STOP_QOS`), which the robot's dynamics node heeds: while
it holds, the node applies zero wheel torque (with a loop beside the motors, the
loop's brake) whatever the controller commands. It never publishes on a command
topic, and never sends False itself: a person releases a stop (``e_stop release ID``,
:mod:`formation_safety.e_stop`), and the monitor, which hears that False, watches the
robot again. A monitor that is restarted thus never lifts a stop either.

Why it stopped a robot is said four ways: an error line in its log, its state on
``/collision_monitor/state`` (``formation_interfaces/MonitorState``, latched: each
stop in force with its reason and since when, and the e-stop's; the trial runner
reads it), its status on ``/diagnostics`` (:func:`formation_common.codecs.
stops_status`: ERROR, one value per stop in force with its reason, for diagnostic
tools), both said on activation, on every change and once a second while active, as
diagnostic_updater does (a status said only once is lost to a reader whose match
comes a moment later), and the stop topics themselves, which the trial's bag
records. It also reports the e-stop (``/e_stop``),
which the dynamics nodes heed on their own, without it.

An odometry in another frame than the world frame, or with a value that is not
finite, is refused (counted on ``/diagnostics``) and moves nothing. A stranger's
odometry that puts two robots close stops them: a false stop, on the safe side.
"""

import sys

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from formation_interfaces.msg import MonitorState
from std_msgs.msg import Bool

from formation_common import names
from formation_common.executor import run_node
from formation_common.lifecycle import STATUS_PERIOD_S, ProjectNode
from formation_common.parameters import (
    NAMESPACE_FORMAT, Param, ParameterError, declare, robot_names)
from formation_common.qos import E_STOP_LISTEN_QOS, STOP_QOS, input_qos
from formation_common import codecs
from formation_safety.stops import DEFAULT_CLEARANCE_M, DEFAULT_ODOM_TIMEOUT_S, StopMonitor


class CollisionMonitorNode(ProjectNode):
    """Lifecycle node around :class:`formation_safety.stops.StopMonitor`."""

    def __init__(self, **kwargs):
        super().__init__(names.COLLISION_MONITOR_NODE, **kwargs)
        self._monitor = None
        self._timer = None
        self._status_timer = None
        self._origin_s = 0.0

    def parameters(self):
        return [
            NAMESPACE_FORMAT,
            Param('robot_ids', [0], 'ids of every robot to watch'),
            Param('safety_radii_m', [1.0], 'their safety radii R_i [m], in the order of '
                  'robot_ids', low=0.0, positive=True),
            Param('clearance_m', DEFAULT_CLEARANCE_M, 'stop both robots of a pair whose '
                  'clearance |q_i - q_j| - R_i - R_j falls below this [m]', low=0.0),
            Param('odom_timeout_s', DEFAULT_ODOM_TIMEOUT_S, 'stop a robot whose odometry has '
                  'not come for this long [s, on the node clock: the trial time in lockstep, '
                  'where it cannot trip]', low=0.0, positive=True),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        self._robots = robot_names(p)
        ids = [int(rid) for rid in p['robot_ids']]
        if len(p['safety_radii_m']) != len(ids) or len(set(ids)) != len(ids):
            raise ParameterError(f'robot_ids must be distinct and safety_radii_m give one radius '
                                 f'each, got {len(ids)} ids ({len(set(ids))} distinct) and '
                                 f'{len(p["safety_radii_m"])} radii')
        self._monitor = StopMonitor(dict(zip(ids, p['safety_radii_m'])), p['clearance_m'],
                                    p['odom_timeout_s'])
        self._stops = {}
        #: When each stop in force (and the e-stop) began [ns, ROS time].
        self._since = {}
        self._state = self.publisher(MonitorState, names.MONITOR_STATE.name, STOP_QOS)
        for rid in ids:
            topic = self._robots.topic(rid, names.SAFETY_STOP)
            self._stops[rid] = self.publisher(Bool, topic, STOP_QOS)
            self.subscribe(Bool, topic, lambda msg, rid=rid: self._on_stop(rid, msg),
                           input_qos(self.mode, 'stop'))
            self.subscribe(Odometry, self._robots.topic(rid, names.ODOM),
                           lambda msg, rid=rid: self._on_odom(rid, msg),
                           input_qos(self.mode, 'sensor'))
        self.subscribe(Bool, names.E_STOP.name, self._on_e_stop, E_STOP_LISTEN_QOS)
        self._set_origin()
        self.get_logger().info(f'watching robots {ids}: clearance below {p["clearance_m"]:g} m '
                               f'or odometry older than {p["odom_timeout_s"]:g} s stops them')

    def _set_origin(self):
        # Lockstep: the node clock is the trial's. Realtime: the robots' trial time
        # starts at their activation, which the runner does together with this one's.
        self._origin_s = 0.0 if self.mode == 'lockstep' else (
            self.get_clock().now().nanoseconds * 1e-9)

    def activate(self):
        self._set_origin()
        # On the node clock: sim time in lockstep, where it advances with /clock.
        self._timer = self.create_timer(self._monitor.odom_timeout_s / 4, self._check_silence)
        # On the steady clock: a stalled /clock must not silence the status.
        self._status_timer = self.create_timer(STATUS_PERIOD_S, self._publish_status,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))

    def deactivate(self):
        for timer in (self._timer, self._status_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._timer = self._status_timer = None

    def on_activate(self, state):
        result = super().on_activate(state)
        self._publish_status()
        return result

    def _now(self):
        """Trial time [s] on the node clock (realtime: since activation)."""
        return self.get_clock().now().nanoseconds * 1e-9 - self._origin_s

    def _active(self):
        return self.active

    def _on_odom(self, rid, msg):
        if not self._active():
            return
        topic = self._robots.topic(rid, names.ODOM)
        frame, stamp, x, y, v = codecs.position(msg)
        if frame != names.WORLD_FRAME:
            self.reject(topic, f'frame {frame[:40]!r}, not {names.WORLD_FRAME!r}')
            return
        try:
            stops = self._monitor.odometry(rid, self._now(), stamp, x, y, v)
        except ValueError as err:
            self.reject(topic, str(err))
            return
        self._apply(stops)

    def _check_silence(self):
        if self._active():
            self._apply(self._monitor.silence(self._now()))

    def _apply(self, stops):
        for stop in stops:
            self._since[stop.robot_id] = self.get_clock().now().nanoseconds
            self._stops[stop.robot_id].publish(codecs.stop_msg(True))
            self.get_logger().error(f'robot {stop.robot_id} STOPPED: {stop.reason}')
        if stops:
            self._publish_status()

    def _on_stop(self, rid, msg):
        # It hears its own True too; only a False (a person's release) changes anything.
        if msg.data:
            return
        reason = self._monitor.release(rid)
        if reason is not None:
            self._since.pop(rid, None)
            self.get_logger().warning(f'robot {rid}: stop released (it was: {reason}); '
                                      'watched again')
            self._publish_status()

    def _on_e_stop(self, msg):
        if self._monitor.e_stop(msg.data, self._now()):
            self._since[names.E_STOP_KEY] = self.get_clock().now().nanoseconds
            if msg.data:
                self.get_logger().error('E-STOP engaged: every robot is stopped')
            else:
                self.get_logger().warning('e-stop released')
            self._publish_status()

    def _publish_status(self):
        if not self._active():
            # Said on activation, with whatever happened before it.
            return
        now_ns = self.get_clock().now().nanoseconds
        status = codecs.stops_status(self.get_fully_qualified_name(), self._monitor)
        array = codecs.diagnostics(status)
        array.header.stamp = codecs.time_of_ns(now_ns)
        self._diagnostics.publish(array)
        self._state.publish(codecs.monitor_state_msg(self._monitor, self._since, now_ns))


def main(args=None):
    """Entry point of ``ros2 run formation_safety collision_monitor``."""
    return run_node(CollisionMonitorNode, args)


if __name__ == '__main__':
    sys.exit(main())
