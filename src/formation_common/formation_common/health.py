"""What a node's 1 Hz status says about its inputs: rates and ages per topic.

The layout is diagnostic_updater's (one ``DiagnosticStatus`` per node, its values
``key: value`` strings); this module only counts, so it imports neither rclpy nor
message types. Times are seconds of a monotonic clock the caller passes in.
"""

from dataclasses import dataclass, field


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
