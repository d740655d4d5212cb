"""Which robot hears which: the link model of the range relay, free of ROS.

A link j -> i is up for a period while the true distance is within the RECEIVER's
communication radius and the period is not lost. Loss is drawn per (link, period)
from the seed alone, so a lockstep trial drops the same messages every run, whatever
the order in which messages arrive. A delay of d periods delivers in period k + d
what was sent in period k (the link state of the sending period).
"""

import math
import random
from collections import defaultdict


def hears(receiver_xy, sender_xy, receiver_comm_radius):
    """Whether a robot at ``receiver_xy`` hears one at ``sender_xy`` [m]: the rule of
    the range relay and of the centralized simulation alike."""
    return math.hypot(receiver_xy[0] - sender_xy[0],
                      receiver_xy[1] - sender_xy[1]) <= receiver_comm_radius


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
        Seed of the loss draws.
    overrides : dict, optional
        ``{(sender, receiver): (delay_s, loss_probability)}``.
    period : float or None
        Control period [s] in lockstep (delays are rounded to whole periods);
        None in realtime (delays stay in seconds).
    """

    def __init__(self, comm_radius, delay_s=0.0, loss_probability=0.0, seed=0, overrides=None,
                 period=None):
        self._radius = dict(comm_radius)
        self._ids = sorted(self._radius)
        self._seed = seed
        self._period = period
        self._links = {}
        for j in self._ids:
            for i in self._ids:
                if i != j:
                    self._links[j, i] = (delay_s, loss_probability)
        for (j, i), value in (overrides or {}).items():
            if (j, i) not in self._links:
                raise RadioError(f'link override {j} -> {i} names an unknown robot or a robot to itself')
            self._links[j, i] = value
        for (j, i), (delay, loss) in self._links.items():
            if not (math.isfinite(delay) and delay >= 0.0 and 0.0 <= loss <= 1.0):
                raise RadioError(f'link {j} -> {i}: delay {delay} s and loss {loss} must be '
                                 f'>= 0 and within [0, 1]')
        self._delay_periods = {link: (round(delay / period) if period else 0)
                               for link, (delay, _) in self._links.items()}
        self.max_delay_periods = max(self._delay_periods.values(), default=0)
        self.max_delay_s = max((delay for delay, _ in self._links.values()), default=0.0)
        self._deliveries = defaultdict(list)   # (receiver, period) -> [(sender, sent period)]
        self._decided = set()
        self._rng = random.Random(seed)

    def delay_s(self, j, i):
        """Delay of link ``j -> i`` [s]."""
        return self._links[j, i][0]

    def in_range(self, positions, j, i):
        """Whether ``j`` is within ``i``'s communication radius at ``positions``."""
        return hears(positions[i], positions[j], self._radius[i])

    def _lost(self, j, i, k):
        loss = self._links[j, i][1]
        if loss <= 0.0:
            return False
        if k is None:
            return self._rng.random() < loss
        return random.Random(f'{self._seed}:{j}:{i}:{k}').random() < loss

    def decide(self, k, positions):
        """Decide every link for (lockstep) period ``k`` from the true ``positions``."""
        if k in self._decided:
            return
        self._decided.add(k)
        for (j, i), d in self._delay_periods.items():
            if self.in_range(positions, j, i) and not self._lost(j, i, k):
                self._deliveries[i, k + d].append((j, k))

    def deliveries(self, i, k):
        """``[(sender, period sent)]`` that robot ``i`` receives in period ``k``, by sender id."""
        return sorted(self._deliveries.get((i, k), ()))

    def forget_before(self, k):
        """Drop the bookkeeping of periods before ``k``."""
        for key in [key for key in self._deliveries if key[1] < k]:
            del self._deliveries[key]
        self._decided = {p for p in self._decided if p >= k}

    def heard_now(self, positions):
        """Realtime: ``{receiver: [senders whose link is up this instant]}``."""
        return {i: [j for j in self._ids if j != i and j in positions and i in positions
                    and self.in_range(positions, j, i) and not self._lost(j, i, None)]
                for i in self._ids}
