"""The collision monitor's decisions, free of ROS: :class:`StopMonitor`.

The monitor knows nothing of the control law. It sees each robot's position and
speed, as its odometry gives them with their stamp, and when that odometry arrived,
and it knows each robot's safety radius R_i. Like Nav2's collision_monitor it has
stop zones and a source timeout, with a single action, stop:

- **clearance**: a pair whose clearance ``|q_i - q_j| - R_i - R_j`` (the clearance
  of ``metrics.json``: 0 is contact of the safety circles) falls below
  ``clearance_m`` stops both its robots. The two latest states need not hold for
  the same instant: a robot whose state is older by ``dt`` than its partner's may
  have covered ``|v| dt`` since, at the speed it had, and that much is taken off
  the clearance (a first-order bound, on the safe side). Measured why: in a
  realtime trial on a starved machine (load average 15-18 on 2 cores) the stamps of
  two robots' latest states were up to 5.7 s apart, since each dynamics node
  integrates every period due when its late timer fires; in a healthy trial they
  are a period or two apart, and the allowance a few centimetres. A pair stops its
  robots as it enters the zone:
  when first seen below the threshold, or below it after having been at or above
  it. So a pair still inside when a person releases its robots does not stop them
  again at once; it does once it has left the zone and comes back.
- **odometry timeout**: a robot whose odometry has not arrived for longer than
  ``odom_timeout_s`` is stopped, since the monitor no longer sees it (Nav2's
  ``source_timeout`` with ``block_if_invalid``). Times are the monitor's own clock
  at arrival, not the stamps, so a robot's clock offset does not matter; in
  lockstep that clock is the trial's, which waits for every robot's state, so the
  timeout cannot trip there (a stalled period is the clock owner's watchdog's case).
  A robot is watched from its first odometry on; its stop is not lifted when its
  odometry comes back.

A stop is latched: the monitor never lifts one by itself. Both robots of a pair
that came too close stand still, so their clearance does not recover on its own,
and releasing on recovery (as Nav2's monitor does when an obstacle moves away)
would hand them back to the law that brought them there. A person lifts a stop
(:meth:`StopMonitor.release`); then the robot is watched again (re-armed), as
said above for a pair still inside.

The e-stop (:meth:`StopMonitor.e_stop`) stops every robot without the monitor's
help (the dynamics nodes heed it themselves); the monitor only reports it, beside
the stops of its own.
"""

import math
from dataclasses import dataclass

#: Stop a pair whose safety circles come closer than this [m]. Below what the
#: shipped scenarios pass at (sparse5_circle 0.60 m, swap4_realtime_workaround live
#: 0.50 m, swap4 1.6 m), above what two robots closing at 0.5 m/s each still cover
#: after a stop: a period of latency and a coast of 0.04 m each (0.5 m/s to rest in
#: 0.34 s under zero torque with swap4's physical parameters), about 0.1 m together.
DEFAULT_CLEARANCE_M = 0.25
#: Stop a robot whose odometry has not come for this long [s]: twice the
#: controllers' own state timeout, wide of the scheduling hiccups of a loaded
#: 2-core machine (100-200 ms).
DEFAULT_ODOM_TIMEOUT_S = 1.0


@dataclass(frozen=True)
class MonitorSettings:
    """The collision monitor's two thresholds, as a trial runner passes them on."""

    clearance_m: float = DEFAULT_CLEARANCE_M
    odom_timeout_s: float = DEFAULT_ODOM_TIMEOUT_S


class MonitorError(ValueError):
    """A monitor that cannot be built, or an odometry it cannot use."""


@dataclass(frozen=True)
class Stop:
    """One robot stopped, and why (a sentence that names the other robot or the age)."""

    robot_id: int
    reason: str


class StopMonitor:
    """Which robots to stop, from their positions and the arrival times of their odometry.

    Parameters
    ----------
    safety_radii : dict of int to float
        ``{robot id: R_i [m]}`` of every robot watched (> 0).
    clearance_m : float
        The stop zone: a pair whose clearance falls below it [m] (>= 0).
    odom_timeout_s : float
        A robot whose odometry is older than this [s] (> 0).

    Raises
    ------
    MonitorError
        For a radius, threshold or timeout outside those ranges or not finite.

    Attributes
    ----------
    stopped : dict of int to str
        The monitor's stops in force: ``{robot id: reason}``.
    e_stop_since : float or None
        When the e-stop was engaged [s], None while it is not.
    """

    def __init__(self, safety_radii, clearance_m=DEFAULT_CLEARANCE_M,
                 odom_timeout_s=DEFAULT_ODOM_TIMEOUT_S):
        bad = {rid: r for rid, r in safety_radii.items() if not (math.isfinite(r) and r > 0)}
        if bad:
            raise MonitorError(f'safety radii must be finite and > 0, got {bad}')
        if not (math.isfinite(clearance_m) and clearance_m >= 0):
            raise MonitorError(f'clearance_m must be finite and >= 0, got {clearance_m}')
        if not (math.isfinite(odom_timeout_s) and odom_timeout_s > 0):
            raise MonitorError(f'odom_timeout_s must be finite and > 0, got {odom_timeout_s}')
        self.radii = dict(safety_radii)
        self.clearance_m = clearance_m
        self.odom_timeout_s = odom_timeout_s
        self.stopped = {}
        self.e_stop_since = None
        self._state = {}
        self._heard = {}
        self._inside = set()
        self._silent = set()

    def odometry(self, robot_id, t, stamp, x, y, speed):
        """Robot ``robot_id`` was at ``(x, y)`` [m] with speed ``speed`` [m/s] at
        ``stamp`` [s, its odometry's], heard at ``t`` [s, the monitor's clock]: the
        stops of the pairs of it that enter the zone.

        Returns
        -------
        list of Stop
            One per robot newly stopped (a robot already stopped keeps its first reason).

        Raises
        ------
        MonitorError
            For a robot not watched, or a value that is not finite; nothing is taken.
        """
        if robot_id not in self.radii:
            raise MonitorError(f'robot {robot_id} is not one the monitor watches')
        if not all(math.isfinite(value) for value in (t, stamp, x, y, speed)):
            raise MonitorError(f'non-finite odometry t = {t}, stamp = {stamp}, x = {x}, '
                               f'y = {y}, v = {speed}')
        self._state[robot_id] = (stamp, x, y, abs(speed))
        self._heard[robot_id] = t
        self._silent.discard(robot_id)
        stops = []
        for other in sorted(self._state):
            if other == robot_id:
                continue
            pair = (min(robot_id, other), max(robot_id, other))
            clearance, allowance = self._clearance(robot_id, other)
            if clearance >= self.clearance_m:
                self._inside.discard(pair)
            elif pair not in self._inside:
                self._inside.add(pair)
                said = f' ({allowance:.3f} m of it allowed for stale state)' if allowance else ''
                for rid, partner in (pair, pair[::-1]):
                    stops += self._stop(rid, f'clearance {clearance:.3f} m to robot {partner}'
                                             f'{said}, below {self.clearance_m:g} m, at '
                                             f't = {t:.3f} s')
        return stops

    def _clearance(self, first, second):
        """The pair's clearance [m] at the later of their two states' stamps, the
        older one's possible travel since taken off, and that allowance [m]."""
        (s1, x1, y1, v1), (s2, x2, y2, v2) = self._state[first], self._state[second]
        allowance = v1 * max(s2 - s1, 0.0) + v2 * max(s1 - s2, 0.0)
        distance = math.hypot(x1 - x2, y1 - y2)
        return distance - self.radii[first] - self.radii[second] - allowance, allowance

    def silence(self, t):
        """The stops of robots whose latest odometry is older than the timeout at ``t``
        [s, the monitor's clock]; each gap of a robot stops it once."""
        stops = []
        for rid, heard in sorted(self._heard.items()):
            age = t - heard
            if age > self.odom_timeout_s and rid not in self._silent:
                self._silent.add(rid)
                stops += self._stop(rid, f'no odometry for {age:.3f} s (timeout '
                                         f'{self.odom_timeout_s:g} s) at t = {t:.3f} s')
        return stops

    def _stop(self, robot_id, reason):
        if robot_id in self.stopped:
            return []
        self.stopped[robot_id] = reason
        return [Stop(robot_id, reason)]

    def release(self, robot_id):
        """A person lifted the stop of ``robot_id``: it is watched again. Returns the
        reason of the stop lifted, or None if it was not stopped."""
        return self.stopped.pop(robot_id, None)

    def e_stop(self, engaged, t):
        """The e-stop is ``engaged`` (True) or released (False) at ``t`` [s]; returns
        whether that changed its state."""
        if engaged == (self.e_stop_since is not None):
            return False
        self.e_stop_since = t if engaged else None
        return True
