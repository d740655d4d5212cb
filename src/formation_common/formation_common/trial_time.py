"""The trial's time: one start instant the nodes of a realtime trial share.

Two kinds of time stamp travel in a trial, each with one meaning:

- a message header (``Odometry``, ``JointState``, ``TwistStamped``, the wheel
  commands, ``DiagnosticArray``) carries the publishing node's ROS clock, as every
  ROS tool and driver expects (``diff_drive_controller`` times out a command by it,
  ``robot_state_publisher`` and tf look transforms up by it);
- the project's own messages (``formation_interfaces``) carry, besides a header
  stamped with the publisher's ROS clock at the instant they hold for, that instant
  as the trial time [s] in their ``t_s`` field: the ROS time since the trial's start
  instant. Receivers compute with ``t_s``; the header is for ROS tools
  (``ros2 topic delay``, message_filters, a plot's time axis).

In lockstep both are the same number: the ROS clock is ``/clock``, which starts at 0
with the trial. In realtime the reference generator owns the trial's time: it takes
its start instant when it is first activated, shifts it by a pause, and publishes
it on ``/trial/start_time`` (``builtin_interfaces/Time``, transient local, and again
every second so that a volatile subscription, the realtime rule, gets it within a
second of joining). A node that needs trial times (the controller, the relay, a
dynamics node with a loop beside the motors, the runner) keeps the start instant it
heard in a :class:`TrialStart`; a node started late hears it like the others, so it
joins the running trial on the trial's time.

The clocks of the hosts must agree (NTP or PTP; one host's do). A robot whose own
clock is off stamps its odometry off by as much; its controller and the relay measure
that offset from the arrivals (:class:`ClockOffset`) before they read a stamp on the
trial's time.

The module imports neither rclpy nor message types.
"""

from formation_common.stamps import AHEAD_LIMIT_S


class TrialStart:
    """The start instant of a realtime trial, as heard.

    A new instant is taken if it is not before the one held (a pause moves it later,
    a second trial on the same nodes starts later) and not in the future beyond
    :data:`formation_common.stamps.AHEAD_LIMIT_S`; anything else is a wrong or hostile
    one, refused: taken, it would shift every trial time the node computes.

    Parameters
    ----------
    start_ns : int or None
        The instant [ns, ROS time], if it is known from the start (lockstep: 0).
    """

    def __init__(self, start_ns=None):
        self.start_ns = start_ns

    def hear(self, start_ns, now_ns):
        """Take ``start_ns`` [ns] heard at ``now_ns`` [ns, ROS time]; returns why it is
        refused, or None."""
        if start_ns > now_ns + round(AHEAD_LIMIT_S * 1e9):
            return (f'a start instant {(start_ns - now_ns) * 1e-9:.3f} s in the future '
                    f'(at most {AHEAD_LIMIT_S:g} s is taken)')
        if self.start_ns is not None and start_ns < self.start_ns:
            return (f'a start instant {(self.start_ns - start_ns) * 1e-9:.3f} s before the '
                    'one heard (the trial\'s start only moves later, by a pause)')
        self.start_ns = start_ns
        return None

    @property
    def known(self):
        """Whether a start instant has been heard."""
        return self.start_ns is not None

    def trial_time(self, ros_ns):
        """The trial time [s] at ROS time ``ros_ns`` [ns] (None before a start instant)."""
        return None if self.start_ns is None else (ros_ns - self.start_ns) * 1e-9

    def ros_ns(self, t):
        """The ROS time [ns] at trial time ``t`` [s] (None before a start instant)."""
        return None if self.start_ns is None else self.start_ns + round(t * 1e9)


def nanoseconds(time_msg):
    """The ROS time [ns] of a ``builtin_interfaces/Time`` (anything with ``sec`` and
    ``nanosec``), exactly."""
    return time_msg.sec * 1_000_000_000 + time_msg.nanosec


class ClockOffset:
    """Where another node's clock stands against this one, from its stamped messages.

    A message stamped ``t`` [s] by the other clock arrives at this clock's ``arrival``
    [ns] = ``t`` + offset + latency, latency >= 0; the smallest ``arrival - t`` seen is
    the best estimate of the offset (within the least latency, well under a
    millisecond on one host). A message handled late, by a process short of CPU,
    only looks older: it never moves the estimate, unlike "the latest stamp plus the
    time since it arrived". It assumes the two clocks run at the same rate, as the
    system clocks of one host do (hosts apart: synchronised by NTP/PTP).
    """

    def __init__(self):
        self.offset_ns = None

    def hear(self, arrival_ns, stamp_s):
        """A message stamped ``stamp_s`` [s] arrived at ``arrival_ns`` [ns] here."""
        offset_ns = arrival_ns - round(stamp_s * 1e9)
        if self.offset_ns is None or offset_ns < self.offset_ns:
            self.offset_ns = offset_ns

    def local(self, stamp_s):
        """This clock's time [ns] at the other clock's ``stamp_s`` [s] (None before
        any message)."""
        return None if self.offset_ns is None else round(stamp_s * 1e9) + self.offset_ns
