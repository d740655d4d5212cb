"""How far ahead of a receiver's own trial time a realtime stamp may be.

In realtime every node's trial time starts at its own activation, and the runner
activates the dynamics nodes and controllers together, then the reference generator:
a stamp a node receives is at most the spread of those activations ahead of its own
trial time (plus a robot clock's ``clock_offset_s``, which the dynamics node adds).
A stamp far beyond that is not a late or early message but a wrong or hostile one,
and it would do harm if taken: the "newer than the last" rule would then refuse every
true message until the trial caught up with it, and a clock estimate
(:class:`formation_controller.prediction.ClockOffset`) would be set off for good. So
it is refused before it is used.

In lockstep a stamp is checked against the period instead (each node's own rule).

The module imports neither rclpy nor message types.
"""

#: Realtime: a stamp more than this ahead of the receiver's own trial time [s] is
#: refused. Wide of the spread of activations (tens of ms, up to a few hundred on a
#: loaded machine) and of the 0.25 s robot clock offsets the tests try; 25 control
#: periods at 50 Hz.
AHEAD_LIMIT_S = 0.5


def ahead_refusal(t, now_s, limit_s=AHEAD_LIMIT_S):
    """Why a stamp ``t`` [s] is refused by a receiver whose own trial time is ``now_s``
    [s], or None if it is at most ``limit_s`` ahead of it."""
    if t > now_s + limit_s:
        return (f'stamp t = {t:.3f} s is {t - now_s:.3f} s ahead of the trial time here '
                f'({now_s:.3f} s; at most {limit_s:g} s is taken)')
    return None


def period_refusal(t, k, period):
    """Lockstep: why a stamp ``t`` [s] is refused by a node whose current period is
    ``k`` (of ``period`` [s]), or None if it is for period ``k`` itself."""
    stamped = round(t / period)
    if stamped == k:
        return None
    when = 'a past' if stamped < k else 'a future'
    return f'stamp t = {t:.3f} s is for {when} period (the period now is t = {k * period:.3f} s)'


def relayed_refusal(stamps, now_s, limit_s=AHEAD_LIMIT_S):
    """Why relayed records stamped ``stamps`` [s] are refused at trial time ``now_s``
    [s], or None. They may be old (a delayed link, a silent neighbour's last record);
    lockstep, none may be stamped after the current period's instant (``limit_s``
    0), realtime none more than ``limit_s`` ahead of the receiver's own trial time."""
    late = next((t for t in stamps if t > now_s + limit_s), None)
    if late is None:
        return None
    return (f'a record stamped t = {late:.3f} s, {late - now_s:.3f} s after the trial time '
            f'here ({now_s:.3f} s; at most {limit_s:g} s is taken)')
