"""Whether a realtime trial keeps real time: :class:`RealTimeWatch`.

A realtime trial is the law's only while every node keeps its period. Starved of CPU
(a busy machine, the whole trial on one core), a controller runs the law at a
fraction of its rate, the physics falls behind the wall clock, and what the trial
records is then the machine's, not the law's: at 2-3 Hz the paper's gains diverged
(measured 2026-12-22, issue 24). The watch follows, from what the runner hears:

- each robot's law instants (the ``t`` of its controller's internals): its control
  rate over the ``window_s`` of its own trial time up to each instant, and its
  longest gap;
- each robot's odometry: how far its newest state was behind the runner's clock
  when the runner looked (reported, not judged: it holds the runner's own lateness
  too; 0.27 s was seen beside three busy processes while every controller ran at
  50 Hz).

A trial is starved once a controller's rate over a window (``window_s`` of its law
instants' own time, up to each one) has stayed below ``fraction`` of its nominal
rate for ``window_s``: a dip of the first second (sparse5 beside a busy process
once ran 39 Hz of 50 over its first second, then 49) is not starvation, a machine
that cannot keep up is. The law instants are stamped on the wall clock (realtime),
so a late runner does not make a controller late; and the windows are on the law's
own time, so a controller that does not run the law (dead, which the runner
reports, or braking while its reference is paused: the trial's time pauses with
it) is not judged while it does not. A physics that falls behind is caught there
too: the controller runs on its robot's odometry, one state at a time, and skips
the states that come in a burst. At the end, :meth:`RealTimeWatch.whole_trial`
holds each controller's rate over the whole trial to the bound, so that no trial
ends clean below it.

Nothing here imports rclpy.
"""

import math
from collections import deque
from dataclasses import dataclass

@dataclass(frozen=True)
class RateBound:
    """The real-time bound: starved below ``fraction`` of the nominal rate over a
    window of ``window_s`` [s] (the runner's ``--rate-bound`` and
    ``--rate-window``)."""

    fraction: float = 0.8
    window_s: float = 1.0

    def __post_init__(self):
        if not (isinstance(self.fraction, (int, float)) and 0.0 < self.fraction <= 1.0):
            raise ValueError(f'the rate bound must be a fraction in (0, 1], got {self.fraction!r}')
        if not (isinstance(self.window_s, (int, float)) and math.isfinite(self.window_s)
                and self.window_s > 0.0):
            raise ValueError(f'the rate window must be a duration > 0 s, got {self.window_s!r}')


class RealTimeWatch:
    """The timing of one realtime trial; see the module docstring.

    Parameters
    ----------
    period : float
        The control period [s].
    controllers : dict
        ``{robot id: name}`` of the node that runs each robot's law, for the report.
    plants : dict
        ``{robot id: name}`` of the node that publishes each robot's odometry.
    bound : RateBound

    Attributes
    ----------
    starved : str or None
        The line that said the trial could not keep real time (set once).
    """

    def __init__(self, period, controllers, plants, bound=RateBound()):
        self.period = period
        self.bound = bound
        self.controllers = dict(controllers)
        self.plants = dict(plants)
        self.starved = None
        self._instants = {rid: deque() for rid in self.controllers}
        self._first = {}
        self._last = {}
        self._gap = dict.fromkeys(self.controllers, 0.0)
        self._newest = {}
        self._lag = dict.fromkeys(self.plants, 0.0)
        self._lowest_rate = {}
        self._below_since = {}
        self._told = False

    def law(self, rid, t):
        """Robot ``rid``'s controller ran the law at trial time ``t`` [s]; its rate
        over the window that ends there is judged at once (:meth:`check` says it)."""
        last = self._last.get(rid)
        if last is not None and t <= last:
            return
        if last is not None:
            self._gap[rid] = max(self._gap[rid], t - last)
        else:
            self._first[rid] = t
        self._last[rid] = t
        instants = self._instants[rid]
        instants.append(t)
        window = self.bound.window_s
        while instants[0] <= t - window:
            instants.popleft()
        if self.starved is not None or t - window < self._first[rid]:
            return
        rate = len(instants) / window
        self._lowest_rate[rid] = min(self._lowest_rate.get(rid, math.inf), rate)
        nominal = 1.0 / self.period
        if rate >= self.bound.fraction * nominal:
            self._below_since.pop(rid, None)
            return
        since = self._below_since.setdefault(rid, t)
        if t - since >= window:
            self._starve(f'{self.controllers[rid]} ran the law at {rate:.1f} Hz of its '
                         f'{nominal:g} Hz ({100.0 * rate / nominal:.0f} %) over the {window:g} s '
                         f'to t = {t:.2f} s, below the bound since t = {since:.2f} s (its longest '
                         f'gap so far {self._gap[rid]:.3f} s)')

    def physics_late(self, name, seconds):
        """The node ``name`` said its physics ran ``seconds`` [s] late at worst (a
        tick that found it that far behind the wall clock, :class:`PeriodLateness` on
        its status): beyond ``(1 - fraction) * window_s`` its real-time factor fell
        below the bound (it integrated less than ``fraction`` of a window in one)."""
        allowed = (1.0 - self.bound.fraction) * self.bound.window_s
        if self.starved is None and seconds > allowed:
            self._starve(f'{name}\'s physics fell {seconds:.3f} s behind the wall clock (more '
                         f'than {allowed:.2f} s: its real-time factor below '
                         f'{self.bound.fraction:g} over {self.bound.window_s:g} s)')

    def state(self, rid, t):
        """Robot ``rid``'s physics published its state of trial time ``t`` [s]."""
        if t > self._newest.get(rid, -math.inf):
            self._newest[rid] = t

    def check(self, now):
        """Look at the trial at the runner's trial time ``now`` [s] (the odometry's
        lag); the line saying it could not keep real time the first time after it
        could not, else None."""
        for rid in self.plants:
            if rid in self._newest:
                self._lag[rid] = max(self._lag[rid], now - self._newest[rid])
        if self.starved is None or self._told:
            return None
        self._told = True
        return self.starved

    def whole_trial(self, rates):
        """At the trial's end: ``rates`` (``{robot id: Hz}``, each controller's law
        instants over the trial's wall time, as ``metrics.json`` has them; a robot
        whose controller died is left out by the caller) against the bound, so that no
        trial ends clean below it; the line if one is below (then kept in
        :attr:`starved`), else None."""
        if self.starved is not None:
            return None
        nominal = 1.0 / self.period
        for rid, rate in rates.items():
            name = self.controllers[rid]
            if rate < self.bound.fraction * nominal:
                return self._starve(f'{name} ran the law at {rate:.1f} Hz of its {nominal:g} Hz '
                                    f'({100.0 * rate / nominal:.0f} %) over the whole trial')
        return None

    def _starve(self, what):
        self.starved = (f'could not keep real time: {what}; the results are not the '
                        f'law\'s (bound: {100.0 * self.bound.fraction:.0f} % of the nominal '
                        f'rate over {self.bound.window_s:g} s)')
        return self.starved

    def lateness(self):
        """``{node: seconds}``: how late each controller was at worst: its longest gap
        between two law instants beyond one period."""
        return {name: max(0.0, self._gap[rid] - self.period)
                for rid, name in self.controllers.items()}

    def odometry_lag(self):
        """``{node: seconds}``: the largest lag of each plant's newest state behind the
        runner's clock when it looked (the runner's own lateness included)."""
        return {name: self._lag[rid] for rid, name in self.plants.items()}

    def timing(self):
        """What ``metrics.json`` keeps of it under ``timing``."""
        late = self.lateness()
        worst = max(late, key=late.get) if late else None
        return {
            'lateness_s': late,
            'worst_lateness': ({'node': worst, 'seconds': late[worst]} if worst is not None
                               else None),
            'odometry_lag_s': self.odometry_lag(),
            'lowest_control_rate_hz': {self.controllers[rid]: rate
                                       for rid, rate in self._lowest_rate.items()},
            'rate_bound': {'fraction': self.bound.fraction, 'window_s': self.bound.window_s},
            'starved': self.starved,
        }


class SilentRobots:
    """Realtime: which robots' odometry stopped coming (a host or its link down, a
    plant that stopped), said once when a robot falls silent for ``silent_s`` of wall
    time and once when it is heard again; :attr:`silences` keeps how long each was."""

    def __init__(self, say, silent_s=0.5):
        self.silent_s = silent_s
        #: ``{robot id: [seconds of each silence, ...]}``, each when it ended.
        self.silences = {}
        self._say = say
        self._last = {}
        self._silent = set()

    def heard(self, rid, now):
        """Robot ``rid``'s odometry came at ``now`` [s, wall]."""
        if rid in self._silent:
            self._silent.discard(rid)
            gap = now - self._last[rid]
            self.silences.setdefault(rid, []).append(round(gap, 3))
            self._say(f'robot {rid}: odometry again after {gap:.2f} s')
        self._last[rid] = now

    def check(self, now):
        """Say each robot silent since more than ``silent_s`` before ``now``."""
        for rid, last in sorted(self._last.items()):
            if rid not in self._silent and now - last > self.silent_s:
                self._silent.add(rid)
                self._say(f'robot {rid}: no odometry for {now - last:.2f} s (its host or its '
                          'link down, or its plant stopped)')
