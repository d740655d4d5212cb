"""Which robot hears which: the link model of the range relay, free of ROS.

A link j -> i is up for a period while the true distance is within the RECEIVER's
communication radius and the period is not lost. Loss is drawn per (link, period)
from the seed alone, so a lockstep trial drops the same messages every run, whatever
the order in which messages arrive: a counter-based hash of (seed, sender, receiver,
period) gives a uniform in [0, 1) (:func:`loss_uniform`), and the link is lost where
it is below the link's loss probability (:func:`link_lost`). A delay of d periods
delivers in period k + d what was sent in period k (the link state of the sending
period). In realtime the draws come, in the order of the decisions, from one
``random.Random(seed)``.

The hearing rule (:func:`hears_xy`) and the loss draw are kernels
(:mod:`formation_loops.kernel`): the fast study engine calls the same functions
compiled.

Who is within whose radius is found through a uniform grid (:func:`heard_sets`):
comparing every robot with every other costs N^2 distance checks per period (7 ms
for 200 robots in pure Python), while a formation keeps its density as it grows, so
cells one communication radius wide leave each robot a bounded number of candidates
in its own and the 8 surrounding cells, and the cost is dominated by sorting the
cell keys: N log N. The decision stays exactly :func:`hears` (receiver's radius,
true distance, ``<=``): candidates are screened with squared distances in numpy,
which round differently from ``math.hypot``, and a relative band of
:data:`SCREEN_MARGIN` around each radius, far wider than those rounding errors, is
decided by :func:`hears` itself, so the sets equal the brute-force ones, including
robots exactly at a radius.
"""

import math
import random
from collections import defaultdict
from itertools import chain, repeat

import numpy as np

from formation_loops.kernel import hypot, kernel

# The 64-bit arithmetic of the loss draws, the same bits in Python and compiled on
# uint64 or int64: Python's integers are unbounded, so every sum and product is
# reduced with _MASK (a no-op on numba's wrapping integers), and every right shift is
# masked to the bits it keeps (on int64 a shift copies the sign bit in).
_MASK = 0xFFFFFFFFFFFFFFFF
_GOLDEN = 0x9E3779B97F4A7C15
_MIX1 = 0xBF58476D1CE4E5B9
_MIX2 = 0x94D049BB133111EB
_LOW33 = (1 << 33) - 1
_LOW34 = (1 << 34) - 1
_LOW37 = (1 << 37) - 1
_LOW53 = (1 << 53) - 1
_TWO_TO_MINUS_53 = 1.0 / 9007199254740992.0


@kernel
def hears_xy(rx, ry, sx, sy, radius):
    """Whether a robot at ``(rx, ry)`` with communication radius ``radius`` hears one
    at ``(sx, sy)`` [m]: their distance (``math.hypot``'s, bit for bit:
    :func:`formation_loops.kernel.hypot`) is at most ``radius``."""
    return hypot(rx - sx, ry - sy) <= radius


def hears(receiver_xy, sender_xy, receiver_comm_radius):
    """Whether a robot at ``receiver_xy`` hears one at ``sender_xy`` [m]: the rule of
    the range relay and of the centralized simulation alike (:func:`hears_xy`)."""
    return hears_xy(receiver_xy[0], receiver_xy[1], sender_xy[0], sender_xy[1],
                    receiver_comm_radius)


@kernel
def _mix64(z):
    """The finalizer of splitmix64 (Stafford's mix 13): a bijection of 64-bit words
    whose every output bit depends on every input bit."""
    z = ((z ^ ((z >> 30) & _LOW34)) * _MIX1) & _MASK
    z = ((z ^ ((z >> 27) & _LOW37)) * _MIX2) & _MASK
    return z ^ ((z >> 31) & _LOW33)


@kernel
def loss_uniform(seed, sender, receiver, period):
    """The uniform in [0, 1) of the loss draw of link ``sender -> receiver`` in
    lockstep period ``period`` of a trial seeded ``seed``: a multiple of 2^-53.

    Each argument is an integer taken modulo 2^64: in Python any int (a negative or
    huge seed included); compiled, an int64 or uint64 (whose bits are the value
    modulo 2^64), so a caller reduces a seed with ``seed % 2**64`` first. The four
    are hashed in turn, each XORed into the hash so far, offset by the golden ratio
    and mixed (:func:`_mix64`): a counter-based generator, every draw independent of
    the order and number of the others; the uniform is the hash's 53 high bits.
    """
    h = _mix64((seed + _GOLDEN) & _MASK)
    h = _mix64(((h ^ sender) + _GOLDEN) & _MASK)
    h = _mix64(((h ^ receiver) + _GOLDEN) & _MASK)
    h = _mix64(((h ^ period) + _GOLDEN) & _MASK)
    return ((h >> 11) & _LOW53) * _TWO_TO_MINUS_53


@kernel
def link_lost(seed, sender, receiver, period, loss):
    """Whether link ``sender -> receiver`` (robot ids) is lost in lockstep period
    ``period`` of a trial seeded ``seed`` (integers as :func:`loss_uniform` takes
    them), at loss probability ``loss`` in [0, 1]: its uniform is below ``loss``
    (never at 0, always at 1)."""
    return loss_uniform(seed, sender, receiver, period) < loss


#: Relative half-width of the band around r^2 left to :func:`hears`. The squared
#: distance and r^2 each carry a few units of 1e-16 of relative error, so outside
#: the band numpy's verdict is the one ``math.hypot`` gives.
SCREEN_MARGIN = 1e-12
# Cells are this much wider than the largest radius, so a robot within reach is in
# an adjacent cell even after the rounding of x / cell (exact up to |x| ~ 1e9 cells).
_CELL_SLACK = 1e-6
_STENCIL = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)], dtype=np.int64)


def heard_sets(positions, comm_radius):
    """Which robots each robot hears.

    Parameters
    ----------
    positions : dict
        ``{robot id: (x, y)}`` [m], finite.
    comm_radius : dict
        ``{robot id: Rc [m]}``, positive, for at least every id of ``positions``.

    Returns
    -------
    dict
        ``{receiver: [senders, ascending]}`` for every id of ``positions``: the
        ``j != i`` with ``hears(positions[i], positions[j], comm_radius[i])``.
    """
    ids = sorted(positions)
    n = len(ids)
    if n < 2:
        return {rid: [] for rid in ids}
    # fromiter: several times faster than np.array of a list of pairs, at every N.
    xy = np.fromiter(chain.from_iterable(positions[rid][:2] for rid in ids), float, 2 * n).reshape(n, 2)
    radius = np.fromiter((comm_radius[rid] for rid in ids), float, n)
    cells = np.floor(xy / (radius.max() * (1.0 + _CELL_SLACK))).astype(np.int64)
    # Shifted so that every neighbouring cell index is >= 0 and one integer key per cell.
    cells -= cells.min(axis=0) - 1
    width = int(cells[:, 1].max()) + 2
    keys = cells[:, 0] * width + cells[:, 1]
    order = np.argsort(keys, kind='stable')
    sorted_keys = keys[order]
    # Every robot's 9 cells at once: the runs of sorted_keys equal to each target.
    target = (keys[:, None] + (_STENCIL[:, 0] * width + _STENCIL[:, 1])).ravel()
    lo = np.searchsorted(sorted_keys, target, 'left')
    count = np.searchsorted(sorted_keys, target, 'right') - lo
    total = int(count.sum())
    # Position within each run, added to the run's start.
    first = np.repeat(np.cumsum(count) - count, count)
    rec = np.repeat(np.repeat(np.arange(n), len(_STENCIL)), count)
    snd = order[np.repeat(lo, count) + np.arange(total) - first]
    distinct = rec != snd
    rec, snd = rec[distinct], snd[distinct]
    diff = xy[rec] - xy[snd]
    d2 = diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1]
    r2 = radius[rec] * radius[rec]
    heard = d2 < r2 * (1.0 - SCREEN_MARGIN)
    for c in np.flatnonzero(~heard & (d2 <= r2 * (1.0 + SCREEN_MARGIN))):
        i, j = ids[rec[c]], ids[snd[c]]
        heard[c] = hears(positions[i], positions[j], comm_radius[i])
    rec, snd = rec[heard], snd[heard]
    # ids are sorted, so sorting by index pairs sorts by id pairs.
    by_pair = np.lexsort((snd, rec))
    rec, snd = rec[by_pair], snd[by_pair]
    ends = np.searchsorted(rec, np.arange(n), 'right')
    starts = np.concatenate(([0], ends[:-1]))
    sender_ids = np.array(ids)[snd].tolist()
    return {rid: sender_ids[s:e] for rid, s, e in zip(ids, starts.tolist(), ends.tolist())}


class RadioError(ValueError):
    """Invalid link parameters."""


class RadioLinks:
    """Link decisions for one trial.

    Parameters
    ----------
    comm_radius : dict
        ``{robot id: Rc [m]}``.
    delay_s, loss_probability : float
        Defaults of every link.
    seed : int
        Seed of the loss draws, any int: the lockstep draws (:func:`link_lost`) take
        it modulo 2^64, the realtime ones seed ``random.Random`` with it.
    overrides : dict, optional
        ``{(sender, receiver): (delay_s, loss_probability)}``.
    period : float or None
        Control period [s] in lockstep (delays are rounded to whole periods);
        None in realtime (delays stay in seconds).

    Raises
    ------
    RadioError
        For an override naming an unknown robot or a robot to itself, or a delay
        or loss out of range.
    """

    def __init__(self, comm_radius, delay_s=0.0, loss_probability=0.0, seed=0, overrides=None,
                 period=None):
        self._radius = dict(comm_radius)
        self._ids = sorted(self._radius)
        self._seed = seed % (1 << 64)
        self._period = period
        # Only the overrides are stored per link: N^2 default entries would cost
        # more to build and walk than the decisions themselves.
        self._default = (delay_s, loss_probability)
        self._overrides = {}
        for (j, i), value in (overrides or {}).items():
            if j == i or j not in self._radius or i not in self._radius:
                raise RadioError(f'link override {j} -> {i} names an unknown robot or a robot to itself')
            self._overrides[j, i] = value
        settings = {'every link': self._default} if len(self._ids) > 1 else {}
        settings.update({f'link {j} -> {i}': value for (j, i), value in self._overrides.items()})
        for name, (delay, loss) in settings.items():
            if not (math.isfinite(delay) and delay >= 0.0 and 0.0 <= loss <= 1.0):
                raise RadioError(f'{name}: delay {delay} s and loss {loss} must be '
                                 f'>= 0 and within [0, 1]')
        self._default_delay_periods = self._periods(delay_s)
        self._delay_periods = {link: self._periods(delay)
                               for link, (delay, _) in self._overrides.items()
                               if self._periods(delay) != self._default_delay_periods}
        self._lossy = any(loss > 0.0 for _, loss in settings.values())
        self.max_delay_periods = max(
            [self._periods(delay) for delay, _ in settings.values()], default=0)
        self.max_delay_s = max([delay for delay, _ in settings.values()], default=0.0)
        # period -> receiver -> [(sender, sent period)]: forgetting a period is then
        # one deletion, not a walk over every receiver (the relay forgets on each message).
        self._deliveries = defaultdict(lambda: defaultdict(list))
        self._decided = set()
        self._rng = random.Random(seed)

    def _periods(self, delay):
        return round(delay / self._period) if self._period else 0

    def delay_s(self, j, i):
        """Delay of link ``j -> i`` [s]."""
        return self._overrides.get((j, i), self._default)[0]

    def _lost(self, j, i, k):
        loss = self._overrides.get((j, i), self._default)[1]
        if loss <= 0.0:
            return False
        if k is None:
            return self._rng.random() < loss
        return link_lost(self._seed, j, i, k, loss)

    def _heard(self, positions):
        return heard_sets({rid: xy for rid, xy in positions.items() if rid in self._radius},
                          self._radius)

    def decide(self, k, positions):
        """Decide every link for (lockstep) period ``k`` from the true ``positions``."""
        if k in self._decided:
            return
        self._decided.add(k)
        for i, senders in self._heard(positions).items():
            if self._lossy:
                senders = [j for j in senders if not self._lost(j, i, k)]
            if not self._delay_periods:
                # One delay for every link: a receiver's deliveries go in at once.
                if senders:
                    self._deliveries[k + self._default_delay_periods][i].extend(
                        zip(senders, repeat(k)))
                continue
            for j in senders:
                delay = self._delay_periods.get((j, i), self._default_delay_periods)
                self._deliveries[k + delay][i].append((j, k))

    def deliveries(self, i, k):
        """``[(sender, period sent)]`` that robot ``i`` receives in period ``k``, by sender id."""
        return sorted(self._deliveries[k].get(i, ())) if k in self._deliveries else []

    def forget_before(self, k):
        """Drop the bookkeeping of periods before ``k``."""
        for period in [period for period in self._deliveries if period < k]:
            del self._deliveries[period]
        self._decided = {p for p in self._decided if p >= k}

    def heard_now(self, positions):
        """Realtime: ``{receiver: [senders whose link is up this instant]}``.

        A robot missing from ``positions`` hears and is heard by no one.
        """
        heard = self._heard(positions)
        # Receivers in ascending order, then senders: the order of the loss draws.
        if not self._lossy:
            return {i: heard.get(i, []) for i in self._ids}
        return {i: [j for j in heard.get(i, ()) if not self._lost(j, i, None)] for i in self._ids}
