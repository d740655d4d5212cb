"""The robot's state at the instant a loop step's command takes effect, from odometry
that is already a few milliseconds old: :class:`StatePredictor`.

Over DDS the loop beside the motors steps on a state that left the robot's driver
one transport ago, and its command is held until the plant's next tick. At the
paper's gains that delay is the loop's whole margin in a fast turn (at
``w = 6 rad/s`` a 5 ms loop diverges with 5 ms of delay; docs/real_robot.md), so the
state is carried forward by its age plus half a motor period (the middle of the
hold) along the rates of the last two odometry messages:

    phi' = phi + w * lead,  v' = v + dv/dt * lead,  w' = w + dw/dt * lead

with ``lead`` at most :data:`MAX_LEAD_S`. Position is left as measured (the torque
law uses v, w and phi). The finite difference doubles, roughly, the noise of a
noisy odometry's v and w: a robot whose odometry is noisy turns it off
(``state_prediction: false``).

The module imports neither rclpy nor message types.
"""

from dataclasses import replace

#: The furthest a state is carried forward [s], and the longest gap between two
#: states whose difference is taken as a rate.
MAX_LEAD_S = 0.01


class StatePredictor:
    """The newest state carried forward by its age; see the module docstring.

    Parameters
    ----------
    r, b : float
        Wheel radius and half axle [m]: the wheel speeds of the state carried forward.
    """

    def __init__(self, r, b):
        self._r, self._b = r, b
        self._last = None
        self._rates = (0.0, 0.0)

    def take(self, stamp, state):
        """The odometry ``state`` (a LoopState) of time ``stamp`` [s, the driver's
        clock] arrived."""
        if self._last is not None and 0.0 < stamp - self._last[0] <= MAX_LEAD_S:
            dt = stamp - self._last[0]
            self._rates = ((state.v - self._last[1].v) / dt, (state.w - self._last[1].w) / dt)
        else:
            self._rates = (0.0, 0.0)
        self._last = (stamp, state)

    def at(self, now, hold_s):
        """The newest state carried to ``now`` [s, the same clock] plus half of
        ``hold_s``, the time its command is held; None before any state."""
        if self._last is None:
            return None
        stamp, state = self._last
        lead = min(max(now - stamp + 0.5 * hold_s, 0.0), MAX_LEAD_S)
        dv, dw = self._rates
        v, w = state.v + dv * lead, state.w + dw * lead
        return replace(state, phi=state.phi + state.w * lead, v=v, w=w,
                       omega_right=(v + self._b * w) / self._r,
                       omega_left=(v - self._b * w) / self._r)
