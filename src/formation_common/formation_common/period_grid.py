"""Once per period on events that come at another rate: :class:`PeriodGrid`.

A controller whose state arrives faster than its period (a driver's odometry at
200 Hz, a 50 Hz law) runs on the first state due each period, at once on its
arrival: a timer of its own would add up to a period of delay. The module imports
neither rclpy nor message types.
"""


class PeriodGrid:
    """Which events of times ``t`` [s] a once-per-``period`` step runs on.

    The runs keep to a grid one period apart, started by the first event: an event
    is due from half a period before its grid instant (events come with jitter; the
    grid, not the last run, sets the next one, so the step runs once per period on
    average whatever the events' rate, on the event nearest each grid instant from
    above). Events that come once per period run every time. After a gap longer
    than a period, and after time went back by more than one (a realtime trial's
    time origin moves when its reference is paused and resumed), the grid starts
    again from the event that ends it.
    """

    def __init__(self, period):
        self.period = period
        self._next = None

    def due(self, t):
        """Whether the step runs on an event of time ``t``; if so, the next is due a
        period later."""
        period = self.period
        if (self._next is None or t >= self._next + period
                or t < self._next - 1.5 * period):
            self._next = t + period
            return True
        if t < self._next - 0.5 * period:
            return False
        self._next += period
        return True
