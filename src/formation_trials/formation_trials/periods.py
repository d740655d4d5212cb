"""What was heard of a trial, per control period, and the :class:`~.trace.Trace` built
from it.

The runner fills a :class:`PeriodLog` from the topics it subscribes to while the
trial runs; the analysis fills one from a recorded bag. Both then build the same
Trace, so ``metrics.json`` means the same thing whichever way it was made.
Nothing here imports rclpy or ROS message types.
"""

import bisect
import math
from collections import defaultdict

import numpy as np

from formation_common import names
from formation_controller.baselines import is_baseline
from formation_lab.simulation import absurd_speed, robot_lyapunov
from formation_lab.trace import Trace

#: Realtime: how long after its instant [s] a period is made a row (by the trial's
#: time of the runner's clock, or of a bag's receive stamps), so that what was
#: stamped for it has come (transport, a process a little short of CPU).
ROW_LAG_S = 0.1


class PeriodLog:
    """Odometry, controller internals and reference samples of a trial, by period.

    With the torque loop at the robot (``torque_loop.at: robot``), each robot's
    torques and Theta_hat come from its loop's ``robot_loop/internals`` instead of
    the controller's internals, and a period is complete only with those too.

    Parameters
    ----------
    scenario : formation_lab.scenario.Scenario
    first_valid : bool, optional
        Keep the first value of each period and refuse a later, different one (the
        lockstep rule: one trusted source per input, and a stranger publishing on
        the same topic cannot replace what the trial's own node sent). Otherwise a
        later value replaces an earlier one (a realtime bag filed by receive time).
    overrun_s : float, optional
        How far past the trial's end [s] a stamp may be and still be taken (beyond
        the one period the last command leads to). Realtime, each node's clock counts
        from its own activation, which comes before the reference generator's, and
        the nodes publish until they are stopped: their last stamps run past the end
        of the trial by that much.

    Every ``add_*`` returns None when the value was taken, or why it was refused:
    a non-finite value, a period outside the trial, a stamp more than ``ahead_s``
    after ``now_s`` (both set by whoever follows the trial as it runs; None: not
    checked, as for a bag read afterwards), or (``first_valid``) a second, different
    value for a period already heard. An identical repeat (a transient-local
    re-delivery) is taken silently.
    """

    def __init__(self, scenario, first_valid=False, overrun_s=0.0):
        self.scenario = scenario
        self.first_valid = first_valid
        self._last_k = scenario.n_periods + 1 + math.ceil(overrun_s / scenario.control_period_s)
        self.ids = [spec.id for spec in scenario.robots]
        self.period = scenario.control_period_s
        self.odom = defaultdict(dict)        # period -> {id: (x, y, yaw, v, w)}
        self.internals = defaultdict(dict)   # period -> {id: dict}
        self.loop = defaultdict(dict)        # period -> {id: dict} (torque loop at the robot)
        self.reference = {}                  # period -> ReferenceSample
        self.at_robot = scenario.torque_loop.at_robot
        #: ``{'law' or 'loop': {robot: record}}``: what stands in for a robot none of
        #: whose controller internals or loop internals can be had (a bag without them).
        self.placeholder = {'law': {}, 'loop': {}}
        # {kind: {robot id (None: the reference): sorted periods filed}}
        self._filed = defaultdict(lambda: defaultdict(list))
        self.control_steps = defaultdict(int)
        self._law_t = {}
        self.neighbour_ages = []
        self.now_s = None
        self.ahead_s = None

    def _k(self, t):
        return round(t / self.period)

    def before_start(self, t):
        """Realtime: whether trial time ``t`` is before the trial's first period (a
        robot's nodes run before the reference generator starts the trial's time);
        such a value is not filed, nor refused."""
        return self._k(t) < 0

    def _check(self, t, values):
        """Why a value for trial time ``t`` (``values``: its numbers) is refused
        whatever the period holds, or None."""
        if not all(math.isfinite(v) for v in (t, *values)):
            return f'non-finite value at t = {t}'
        # One period past the last: the state the last command leads to.
        if not 0 <= self._k(t) <= self._last_k:
            return (f'stamp t = {t:.3f} s is outside the trial '
                    f'(0 to {self._last_k * self.period:g} s)')
        if self.now_s is not None and t > self.now_s + self.ahead_s:
            return (f'stamp t = {t:.3f} s is more than {self.ahead_s:g} s ahead of the '
                    f'trial time here ({self.now_s:.3f} s)')
        return None

    def _second(self, k, previous, value):
        """Why ``value`` may not follow ``previous`` in period ``k``, or None."""
        if self.first_valid and previous is not None and previous != value:
            return f'a second, different value for t = {k * self.period:.3f} s (the first is kept)'
        return None

    def add_odom(self, rid, t, state):
        """Robot ``rid``'s ``(x, y, yaw, v, w)`` at trial time ``t``."""
        refused = self._check(t, state)
        if refused is None:
            k = self._k(t)
            refused = self._second(k, self.odom.get(k, {}).get(rid), state)
            if refused is None:
                self._file('state', rid, k)
                self.odom[k][rid] = state
        return refused

    def add_internals(self, rid, record):
        """Robot ``rid``'s internals record (a dict keyed by the internals fields)."""
        refused = self._check(record['t'], record.values())
        if refused is None:
            k = self._k(record['t'])
            previous = self.internals.get(k, {}).get(rid)
            refused = self._second(k, previous, record)
            if refused is None:
                self._file('law', rid, k)
                self.internals[k][rid] = record
                # Each law instant counts, not each period filed: an external plant's
                # law instants jitter about the period grid, and two may fall in one.
                if self._law_t.get(rid) != record['t']:
                    self._law_t[rid] = record['t']
                    self.control_steps[rid] += 1
                    if record['neighbours_heard']:
                        self.neighbour_ages.append(record['neighbour_age_s'])
        return refused

    def add_loop_internals(self, rid, record):
        """Robot ``rid``'s loop internals record (a dict with ``t``, ``tau_right``,
        ``tau_left`` and ``theta_hat_0`` ... ``theta_hat_5``)."""
        refused = self._check(record['t'], record.values())
        if refused is None:
            k = self._k(record['t'])
            refused = self._second(k, self.loop.get(k, {}).get(rid), record)
            if refused is None:
                self._file('loop', rid, k)
                self.loop[k][rid] = record
        return refused

    def add_reference(self, ref):
        """A :class:`~reference_generator.trajectories.ReferenceSample`."""
        refused = self._check(ref.t, [getattr(ref, name) for name in ref.__dataclass_fields__])
        if refused is None:
            k = self._k(ref.t)
            refused = self._second(k, self.reference.get(k), ref)
            if refused is None:
                self._file('reference', None, k)
                self.reference[k] = ref
        return refused

    def timing(self, wall_s):
        """Achieved control rate per robot and the age of the neighbour terms used."""
        ages = np.array(self.neighbour_ages)
        return {
            'wall_time_s': wall_s,
            'control_rate_hz': {str(r): self.control_steps[r] / max(wall_s, 1e-9) for r in self.ids},
            'neighbour_age_s': {
                'p50': float(np.percentile(ages, 50)) if ages.size else None,
                'p99': float(np.percentile(ages, 99)) if ages.size else None,
                'max': float(ages.max()) if ages.size else None},
        }

    def complete(self, k):
        """Whether everything of lockstep period ``k`` has been heard."""
        return (k in self.reference and len(self.odom.get(k, ())) == len(self.ids)
                and len(self.internals.get(k, ())) == len(self.ids)
                and (not self.at_robot or len(self.loop.get(k, ())) == len(self.ids)))

    def missing(self, k):
        """Who has not been heard of for period ``k``, for a stall report."""
        out = [] if k in self.reference else [names.REFERENCE.name]
        out += [self.scenario.robot_names.topic(r, names.ODOM) for r in self.ids if r not in self.odom.get(k, {})]
        out += [self.scenario.robot_names.topic(r, names.INTERNALS) for r in self.ids
                if r not in self.internals.get(k, {})]
        if self.at_robot:
            out += [self.scenario.robot_names.topic(r, names.LOOP_INTERNALS) for r in self.ids
                    if r not in self.loop.get(k, {})]
        return out

    def _file(self, kind, rid, k):
        filed = self._filed[kind][rid]
        if not filed or k > filed[-1]:
            filed.append(k)
        elif filed[bisect.bisect_left(filed, k)] != k:
            bisect.insort(filed, k)

    def _held(self, kind, rid, k):
        """The period of the newest ``kind`` of robot ``rid`` filed at period ``k`` or
        before it; if none is, the first filed (a stream that began after ``k``: its
        first value stands for the instants before it); None if nothing is filed."""
        filed = self._filed[kind][rid]
        if not filed:
            return None
        i = bisect.bisect_right(filed, k)
        return filed[i - 1] if i else filed[0]

    def sample_row(self, k):
        """Realtime: make period ``k`` a row. What was stamped for it is kept; a robot
        (or the reference) not heard for it holds its newest value stamped before it,
        as a sample-and-hold of each stream on the trial's time, so that a row never
        pairs one robot's state of one instant with another's of a later one (the
        rows of the latest values at each period of receive time did, by periods on
        a busy machine). False (nothing filed) while something has no value yet."""
        kinds = [('state', self.odom), ('law', self.internals)]
        if self.at_robot:
            kinds.append(('loop', self.loop))
        held = {}
        j = self._held('reference', None, k)
        if j is None:
            return False
        for kind, table in kinds:
            for rid in self.ids:
                i = self._held(kind, rid, k)
                if i is not None:
                    held[kind, rid] = table[i][rid]
                elif rid in self.placeholder.get(kind, {}):
                    held[kind, rid] = self.placeholder[kind][rid]
                else:
                    return False
        self.reference.setdefault(k, self.reference[j])
        for (kind, rid), value in held.items():
            dict(kinds)[kind][k].setdefault(rid, value)
        return True


def build_trace(log, rows, diverged=None):
    """A :class:`Trace` of the first ``rows`` complete periods of a :class:`PeriodLog`."""
    sc = log.scenario
    specs = sc.robots
    n = len(specs)
    shape = (rows, n)
    arrays = {name: np.zeros(shape) for name in ('x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref', 'phi_e')}
    theta_hat = np.zeros((rows, n, 6))
    torque = np.zeros((rows, n, 2))
    heading_ref = np.zeros(rows)
    lyapunov = np.zeros(rows)
    mbar = [spec.physical.mbar() for spec in specs]
    theta_true = np.array([spec.physical.true_theta() for spec in specs])
    # phi_II (37) is the paper's law's; a baseline has none (NaN, as in the simulation).
    inv_gamma = (None if is_baseline(sc.controller)
                 else [1.0 / g for g in sc.controller.gamma_diag])
    hits = np.zeros(n, dtype=int)
    for k in range(rows):
        ref = log.reference[k]
        heading_ref[k] = ref.phi
        for c, spec in enumerate(specs):
            x, y, yaw, v, w = log.odom[k][spec.id]
            rec = log.internals[k][spec.id]
            # The torque law's own figures: the controller's, or its loop's.
            law = log.loop[k][spec.id] if log.at_robot else rec
            arrays['x'][k, c], arrays['y'][k, c], arrays['yaw'][k, c] = x, y, yaw
            arrays['v'][k, c], arrays['w'][k, c] = v, w
            arrays['x_ref'][k, c] = ref.x + spec.offset[0]
            arrays['y_ref'][k, c] = ref.y + spec.offset[1]
            arrays['phi_e'][k, c] = rec['phi_e']
            used = [law[f'theta_hat_{m}'] for m in range(6)]
            theta_hat[k, c] = used
            torque[k, c] = (law['tau_right'], law['tau_left'])
            if spec.torque_limit is not None:
                hits[c] += sum(abs(tau) > spec.torque_limit for tau in torque[k, c])
            if inv_gamma is None:
                lyapunov[k] = math.nan
            else:
                lyapunov[k] += robot_lyapunov(rec['lyapunov_share'], (rec['v_e'], rec['w_e']),
                                              used, mbar[c], theta_true[c], inv_gamma)
    arrays['yaw'] = np.unwrap(arrays['yaw'], axis=0)
    return Trace(
        robot_ids=tuple(spec.id for spec in specs),
        safety_radius=np.array([spec.safety_radius for spec in specs]),
        t=np.arange(rows) * sc.control_period_s, **arrays, heading_ref=heading_ref,
        theta_hat=theta_hat, theta_true=theta_true, torque=torque, lyapunov=lyapunov,
        lyapunov_applies=inv_gamma is not None and all(
            spec.physical.d11 == spec.physical.d22 for spec in specs),
        torque_limit_hits=hits, sample_every=sc.sample_every, diverged=diverged)


def divergence(log, k, limits):
    """``{robot, t_s, reason}`` for the first robot of period ``k`` whose state is
    non-finite or beyond the scenario's divergence ``limits``; None if none is."""
    for rid, (x, y, yaw, v, w) in log.odom[k].items():
        if not all(math.isfinite(value) for value in (x, y, yaw, v, w)):
            reason = 'non-finite state'
        else:
            reason = absurd_speed(v, w, limits)
        if reason:
            return {'robot': rid, 't_s': k * log.period, 'reason': reason}
    return None
