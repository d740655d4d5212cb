"""The robot's state at the instant a loop step's command takes effect, from odometry
that is already a few milliseconds old: :class:`StatePredictor`.

Over DDS the loop beside the motors steps on a state that left the robot's driver
one transport ago, and its command takes effect at the plant's next update (a
ros2_control cycle reads the state, updates its controllers with the newest command
and writes it), to be held for one motor period. At the paper's gains that delay is
the loop's whole margin in a fast turn (at ``w = 6 rad/s`` a 5 ms loop diverges with
5 ms of delay; docs/real_robot.md), so the state is carried forward to the middle of
that hold, the first update after now plus half a period from the state's stamp,
along the rates of the last two odometry messages:

    phi' = phi + w * lead,  v' = v + dv/dt * lead,  w' = w + dw/dt * lead

with ``lead`` at most :data:`MAX_LEAD_S`. Position is left as measured (the torque
law uses v, w and phi). The finite difference doubles, roughly, the noise of a
noisy odometry's v and w: a robot whose odometry is noisy turns it off
(``state_prediction: false``).

The module imports neither rclpy nor message types.
"""

import math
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

    def at(self, now, period):
        """The newest state carried to the middle of the plant's first update period
        after ``now`` [s, the same clock], its updates ``period`` [s] apart from the
        state's stamp; None before any state."""
        if self._last is None:
            return None
        stamp, state = self._last
        # A ratio that rounding made 3.0000000000000004 is 3 updates, not 4.
        updates = max(1, math.ceil((now - stamp) / period - 1e-9))
        lead = min((updates + 0.5) * period, MAX_LEAD_S)
        dv, dw = self._rates
        v, w = state.v + dv * lead, state.w + dw * lead
        return replace(state, phi=state.phi + state.w * lead, v=v, w=w,
                       omega_right=(v + self._b * w) / self._r,
                       omega_left=(v - self._b * w) / self._r)
