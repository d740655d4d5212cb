"""Message <-> value conversions of the safety path: the position the monitor takes
from an Odometry, the stop states (``std_msgs/Bool``) and the monitor's status on
``/diagnostics``, which the trial runner reads back (:func:`stops_in`)."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Bool

from formation_common import names


def position(msg):
    """``(frame, stamp [s], x, y, v)`` of an Odometry message: its header's frame and
    stamp, its position and its forward speed (twist ``linear.x``)."""
    point = msg.pose.pose.position
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return msg.header.frame_id, stamp, point.x, point.y, msg.twist.twist.linear.x


def stop_msg(stopped):
    """The ``std_msgs/Bool`` of a stop state: True stops, False releases."""
    return Bool(data=bool(stopped))


def status_name(fqn):
    """The name of the stops status of the monitor node ``fqn``."""
    return fqn + names.STOPS_STATUS_SUFFIX


def stops_status(fqn, monitor):
    """The ``DiagnosticStatus`` of a :class:`formation_safety.stops.StopMonitor`: ERROR
    while any robot is held stopped (by the monitor or the e-stop), one value per
    stop in force with its reason, and the monitor's two thresholds."""
    values = [KeyValue(key=names.STOP_KEY_FORMAT.format(id=rid), value=reason)
              for rid, reason in sorted(monitor.stopped.items())]
    if monitor.e_stop_since is not None:
        values.append(KeyValue(key=names.E_STOP_KEY,
                               value=f'engaged at t = {monitor.e_stop_since:.3f} s: every '
                                     'robot is stopped'))
    held = [value.key for value in values]
    return DiagnosticStatus(
        level=DiagnosticStatus.ERROR if held else DiagnosticStatus.OK, name=status_name(fqn),
        message=f'stopped: {", ".join(held)}' if held else 'no robot stopped',
        values=values + [KeyValue(key='clearance_m', value=f'{monitor.clearance_m:g}'),
                         KeyValue(key='odom_timeout_s', value=f'{monitor.odom_timeout_s:g}')])


def diagnostics(status):
    """A ``DiagnosticArray`` of the one ``status`` (its stamp left to the caller)."""
    return DiagnosticArray(status=[status])


def stops_in(msg, fqn='/' + names.COLLISION_MONITOR_NODE):
    """``{key: reason}`` of the stops in force that the status of monitor ``fqn`` in
    the DiagnosticArray ``msg`` reports (``robot_<id>``, ``e_stop``); empty if none."""
    found = {}
    for status in msg.status:
        if status.name == status_name(fqn):
            found = {value.key: value.value for value in status.values
                     if value.key == names.E_STOP_KEY
                     or value.key.startswith(names.STOP_KEY_FORMAT.split('{')[0])}
    return found
