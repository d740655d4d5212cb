"""What a node's 1 Hz status says about its inputs (rates and ages per topic,
:class:`InputHealth`) and about its own periodic work (the rate it achieves and how
late it ran at worst, :class:`PeriodLateness`).

The layout is diagnostic_updater's (one ``DiagnosticStatus`` per node, its values
``key: value`` strings); this module only counts, so it imports neither rclpy nor
message types. Times are seconds of a monotonic clock the caller passes in.
"""

from dataclasses import dataclass, field

#: How a status key of :class:`PeriodLateness` ends (the runner reads it).
LATENESS_KEY = 'largest lateness [s]'
#: What a dynamics node's :class:`PeriodLateness` measures: how late its physics ran.
PHYSICS_TICK = 'physics tick'


@dataclass
class _Input:
    count: int = 0
    last_s: float | None = None


@dataclass
class InputHealth:
    """Arrivals per input topic, reported as a rate over the last report's window
    and the age of the newest message.

    Parameters
    ----------
    start_s : float
        When counting began (the first window starts there).
    """

    start_s: float
    _inputs: dict = field(default_factory=dict)

    def expect(self, topic):
        """Report ``topic`` from now on, also before its first message ("never")."""
        self._inputs.setdefault(topic, _Input())

    def heard(self, topic, now_s):
        """One message on ``topic`` at ``now_s``."""
        entry = self._inputs.setdefault(topic, _Input())
        entry.count += 1
        entry.last_s = now_s

    def report(self, now_s):
        """``[(key, value), ...]``: ``rate <topic>`` [Hz] since the last report and
        ``age <topic>`` [s] of its newest message (``never``); starts a new window."""
        window = max(now_s - self.start_s, 1e-9)
        values = []
        for topic in sorted(self._inputs):
            entry = self._inputs[topic]
            values.append((f'rate {topic}', f'{entry.count / window:.1f}'))
            values.append((f'age {topic}', 'never' if entry.last_s is None
                           else f'{now_s - entry.last_s:.3f}'))
            entry.count = 0
        self.start_s = now_s
        return values

    def clear(self):
        """Forget every topic (the node was cleaned up)."""
        self._inputs.clear()


@dataclass
class PeriodLateness:
    """How a node's periodic work keeps its period: each run against the one before.

    Parameters
    ----------
    period_s : float
        The nominal period [s].
    what : str
        What runs each period, for the status keys (``law``, ``physics tick`` ...).

    Attributes
    ----------
    worst_s : float
        The longest time between two runs beyond one period [s].
    """

    period_s: float
    what: str
    worst_s: float = 0.0
    _last_s: float | None = None
    _count: int = 0
    _window_s: float | None = None

    def ran(self, now_s):
        """The work ran at ``now_s`` [s, monotonic]."""
        if self._last_s is not None:
            self.worst_s = max(self.worst_s, now_s - self._last_s - self.period_s)
        if self._window_s is None:
            self._window_s = now_s
        self._last_s = now_s
        self._count += 1

    def report(self, now_s):
        """``[(key, value), ...]``: the achieved rate [Hz] since the last report (none
        before the first run), the nominal one and the largest lateness; starts a new
        window."""
        nominal = 1.0 / self.period_s
        values = [(f'{self.what} rate [Hz]', 'not run yet' if self._window_s is None else
                   f'{self._count / max(now_s - self._window_s, 1e-9):.1f}'),
                  (f'{self.what} nominal rate [Hz]', f'{nominal:g}'),
                  (f'{self.what} {LATENESS_KEY}', f'{self.worst_s:.3f}')]
        if self._window_s is not None:
            self._window_s = now_s
            self._count = 0
        return values
