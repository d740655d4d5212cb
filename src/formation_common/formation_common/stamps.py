"""The windows a node holds the stamps of its inputs to.

Lockstep: a message is for one period, and a node takes only those for its current
one (:func:`period_refusal`); a relayed record may be older (a delayed link) but never
stamped after the current period (:func:`relayed_refusal`).

Realtime: the clocks of the senders need not agree with the receiver's (each node's
trial time starts at its own activation, a real robot stamps with its own clock; the
controller measures the offsets, :class:`formation_common.trial_time.ClockOffset`),
so a stamp is held to its own source: not older than the last one taken from it (where
order matters), and not further ahead of that one than the time since it came plus
:data:`AHEAD_LIMIT_S` (:class:`StampWindow`). A stamp beyond is not a late or early
message but a wrong or hostile one, and it would do harm if taken: the "not older than
the last" rule would then refuse every true message until the trial caught up with
it, and a clock estimate would be set off for good.

The module imports neither rclpy nor message types.
"""

#: Realtime: how much further [s] a source's stamp may have advanced since its last
#: one than the time between their arrivals. Consecutive messages of one source differ
#: from that by the difference of their latencies: milliseconds, up to a few hundred on
#: a loaded machine; 25 control periods at 50 Hz.
AHEAD_LIMIT_S = 0.5


def ahead_refusal(t, last_t, elapsed_s, limit_s=AHEAD_LIMIT_S):
    """Realtime: why a stamp ``t`` [s] is refused from a source whose last stamp taken,
    ``elapsed_s`` [s] ago, was ``last_t`` (None: none yet, nothing to hold it to), or
    None."""
    if last_t is not None and t > last_t + elapsed_s + limit_s:
        return (f'stamp t = {t:.3f} s is {t - last_t:.3f} s after the last taken from its '
                f'source, which came {elapsed_s:.3f} s ago (at most {limit_s:g} s more is '
                'taken)')
    return None


class StampWindow:
    """Realtime: the last stamp a receiver took from each of its sources, and when.

    Parameters
    ----------
    limit_s : float
        :data:`AHEAD_LIMIT_S` by default.
    """

    def __init__(self, limit_s=AHEAD_LIMIT_S):
        self.limit_s = limit_s
        self._last = {}   # source -> (stamp [s], arrival [s])

    def admit(self, stamps, now_s, in_order=True):
        """Take ``stamps`` (``{source: t}``) arrived at ``now_s`` [s], unless one is
        refused; returns why, or None (then they are the sources' last). ``in_order``:
        a stamp older than its source's last is refused too."""
        for source, t in stamps.items():
            last_t, arrival = self._last.get(source, (None, now_s))
            if in_order and last_t is not None and t < last_t:
                return f'stamp t = {t:.3f} s is older than the last, {last_t:.3f} s'
            refused = ahead_refusal(t, last_t, now_s - arrival, self.limit_s)
            if refused:
                return refused
        for source, t in stamps.items():
            self._last[source] = (t, now_s)
        return None

    def shift(self, shift_s):
        """The trial's time went back by ``shift_s`` [s] (its start instant moved that
        much later, a pause: :mod:`formation_common.trial_time`). Held stamps that are
        trial times now stand ``shift_s`` earlier, so the sources' next stamps, on the
        new time, are in order with them, and one still on the old time is ahead."""
        self._last = {source: (t - shift_s, arrival)
                      for source, (t, arrival) in self._last.items()}


def period_refusal(t, k, period):
    """Lockstep: why a stamp ``t`` [s] is refused by a node whose current period is
    ``k`` (of ``period`` [s]), or None if it is for period ``k`` itself."""
    stamped = round(t / period)
    if stamped == k:
        return None
    when = 'a past' if stamped < k else 'a future'
    return f'stamp t = {t:.3f} s is for {when} period (the period now is t = {k * period:.3f} s)'


def relayed_refusal(stamps, t_now, slack_s):
    """Lockstep: why relayed records stamped ``stamps`` [s] are refused in the period of
    instant ``t_now`` [s], or None. They may be old (a delayed link), but none may be
    stamped after ``t_now`` (by more than ``slack_s``: a stamp's nanoseconds)."""
    late = next((t for t in stamps if t > t_now + slack_s), None)
    if late is None:
        return None
    return (f'a record stamped t = {late:.3f} s, after the period now (t = {t_now:.3f} s)')
