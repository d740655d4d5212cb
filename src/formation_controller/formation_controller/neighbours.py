"""What one robot knows of its neighbours between hearings: a memory, free of ROS.

The law needs, for every neighbour j, its state (phase 1) and its phase-1 terms
(phase 2). A radio that drops a message would, without memory, remove j from the
sum for that period: the potential switches off and on, which the law's proof
does not allow and which, at 10 % loss, made the four-robot swap diverge. And a
robot whose controller died would be forgotten by the others the moment its
broadcasts stopped, however close it was.

So a robot keeps the latest broadcast (state and terms) and the latest relayed
state of every robot it may interact with, and at each control instant uses:

1. what it heard for this instant, if it did (lockstep round 1, then round 2);
2. otherwise j's latest broadcast, frozen, while it is at most ``hold_s`` old and
   not more than ``silent_s`` older than j's latest relayed state;
3. otherwise j's latest relayed state (its dynamics still publish, its controller
   is silent: realtime only, where relayed states are kept), with the terms of a
   robot that does not try to move (:func:`terms_at_rest`), while that state is at
   most ``hold_s`` old;
4. otherwise nothing: j is forgotten, and said to be.

Silence is not always a lost message: a robot that left the radio range is not heard
either, and the paper's law has forgotten it (its potential is zero beyond ``b_ij <=
Rc_i``). So a remembered neighbour is kept only while it cannot have left robot i's
range ``Rc_i`` since its newest stamp ``t_j`` (:meth:`NeighbourMemory.within_range`)::

    |q_i(t) - q_j(t_j)| + (max(|v_j|, v_bound) + |v_i|) (t - t_j)  <=  Rc_i

``q_i(t), v_i`` is robot i's own state now, ``q_j(t_j), v_j`` j's newest known state
(broadcast or relayed, never predicted) and ``v_bound`` the fastest a neighbour is
taken to move (``speed_bound``). The left side bounds how far j can be now; where it
stays within ``Rc_i`` j is in range, so its silence is a lost message and it is
bridged; where it exceeds ``Rc_i`` j may have left, and it is forgotten at once.
With a lossless radio a neighbour that left is therefore forgotten at the first
instant it is not heard, exactly as the memory-free law forgets it: j was heard at
``t_j`` and is beyond ``Rc_i`` at ``t``, so it travelled at least the gap, which
``v_bound (t - t_j)`` covers (``|v_i|`` covers robot i's own motion since the relay
decided, on a delayed link). This never switches a potential inside
``b_ij - (max(|v_j|, v_bound) + |v_i|) (t - t_j)``: nearer than that, the test
keeps the neighbour. In the band just inside ``b_ij`` (only where ``b_ij`` is within
that reach of ``Rc_i``, as the default ``b_ij = Rc`` is) a neighbour forgotten for a
lost message takes away a potential that is, with all the derivatives the law uses,
all but zero there (docs/equations.md, "The neighbour memory").

A remembered neighbour is also skipped while the state used for it is at least
``b_ij`` away: its potential and every derivative the law uses are exactly zero
there. Forgetting one within ``b_ij`` after ``hold_s`` is the single remaining
switch, and it is logged by the nodes.

With ``predict`` on, every state used is first advanced from its stamp to the
instant of use along the neighbour's own ``v, w``
(:func:`formation_controller.prediction.advance_state`, over at most
:data:`~formation_controller.prediction.HORIZON_S`), and a remembered broadcast's
terms by their rates: the hold and the ``b_ij`` test above then work on the
predicted state (the range test on the newest known one). A state heard for this very instant is used as it is. Rule 2 then
takes the neighbour's state from its latest relayed state when that is newer than
its latest broadcast (realtime: the dynamics node's odometry, relayed every period,
is fresher than what the controller last broadcast, and it still moves when the
controller stalls and the robot brakes); the terms stay the broadcast's, each
advanced from its own stamp. Without prediction state and terms come from the same
broadcast, so that they hold for the same instant.

The rules are kernels on floats (:mod:`formation_loops.kernel`), which the fast study
engine calls compiled on its arrays of the memory: the range test
(:func:`range_kept`), the choice among rules 2-4 (:func:`recall_rule`), how far to
predict (:func:`ahead_s`) and the ``b_ij`` test (:func:`beyond_b`). Their distances
are :func:`formation_loops.kernel.hypot`: ``math.hypot`` bit for bit, which numba's ``math.hypot`` (the C
library's) is not. :class:`NeighbourMemory` keeps the records and calls them.
"""

import math
from dataclasses import dataclass

from formation_loops.kernel import hypot, kernel
from formation_controller.law import LawError, NeighbourState, SharedTerms
from formation_controller.prediction import HORIZON_S, advance_state, advance_terms

#: The default fastest speed [m/s] a neighbour is taken to move between hearings
#: (``speed_bound``): above the shipped scenarios' peak of 0.93 m/s (their reference
#: moves at 0.5 m/s). A robot measured faster is taken at its own speed.
SPEED_BOUND_MPS = 1.0


#: :func:`recall_rule`'s codes: rule 4, j is forgotten.
RECALL_NONE = 0
#: Rule 2 with the broadcast's own state (and its terms).
RECALL_BROADCAST = 1
#: Rule 2 with the relayed state (newer, and predicting) and the broadcast's terms.
RECALL_BROADCAST_RELAYED = 2
#: Rule 3: the relayed state with :func:`terms_at_rest`.
RECALL_AT_REST = 3

@kernel
def range_kept(t, own_x, own_y, own_v, t_j, x_j, y_j, v_j, speed_bound, comm_radius):
    """The range test of the module docstring: whether neighbour j, whose newest known
    state (broadcast or relayed, never predicted) is stamped ``t_j`` [s] with position
    ``(x_j, y_j)`` [m] and speed ``v_j`` [m/s], cannot have left robot i's range
    ``comm_radius`` (``Rc_i`` [m]) by ``t`` [s], robot i being at ``(own_x, own_y)``
    with speed ``own_v`` at ``t``; ``speed_bound`` is ``v_bound`` [m/s]."""
    reach = (max(abs(v_j), speed_bound) + abs(own_v)) * max(t - t_j, 0.0)
    return hypot(own_x - x_j, own_y - y_j) + reach <= comm_radius


@kernel
def recall_rule(t, has_broadcast, broadcast_t, has_state, state_t, hold_s, silent_s, predict):
    """Which of rules 2-4 (module docstring) gives neighbour j at ``t`` [s], not heard
    for ``t``: a ``RECALL_*`` code.

    ``has_broadcast`` (bool): a broadcast of j is kept, stamped ``broadcast_t`` [s];
    ``has_state`` (bool): a relayed state of j is kept, stamped ``state_t`` [s] (a
    stamp is not read where its flag is False); ``hold_s``, ``silent_s`` [s] and
    ``predict`` (bool) as :class:`NeighbourMemory` takes them. Rule 2 while the
    broadcast is at most ``hold_s`` old and not more than ``silent_s`` older than a
    relayed state within the hold: :data:`RECALL_BROADCAST_RELAYED` when predicting
    and that relayed state is newer than the broadcast, else :data:`RECALL_BROADCAST`;
    otherwise :data:`RECALL_AT_REST` while the relayed state is within the hold;
    otherwise :data:`RECALL_NONE`.
    """
    broadcast_ok = has_broadcast and t - broadcast_t <= hold_s
    state_ok = has_state and t - state_t <= hold_s
    if broadcast_ok and (not state_ok or state_t - broadcast_t <= silent_s):
        if predict and state_ok and state_t > broadcast_t:
            return RECALL_BROADCAST_RELAYED
        return RECALL_BROADCAST
    if state_ok:
        return RECALL_AT_REST
    return RECALL_NONE


@kernel
def ahead_s(age, predict):
    """How far [s] to advance what is ``age`` [s] old: up to :data:`~formation_controller.
    prediction.HORIZON_S` if ``predict`` (bool), else 0."""
    return min(age, HORIZON_S) if predict else 0.0


@kernel
def beyond_b(own_x, own_y, x_j, y_j, b):
    """Whether neighbour j at ``(x_j, y_j)`` is at least ``b`` (``b_ij`` [m]) from
    robot i at ``(own_x, own_y)``: its potential and every derivative the law uses
    are zero there."""
    return hypot(own_x - x_j, own_y - y_j) >= b


def terms_at_rest(robot_id):
    """The phase-1 terms of a robot whose controller is silent: no velocity it
    wants (alpha_v = alpha_v_dot = 0) and no heading term (phi_e A_Omega = 0)."""
    return SharedTerms(robot_id, (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0, (0.0, 0.0))


@dataclass(frozen=True)
class Known:
    """One neighbour as used at a control instant.

    Attributes
    ----------
    neighbour : formation_controller.law.NeighbourState
    terms : formation_controller.law.SharedTerms or None
        None when the neighbour was heard this instant (its terms, of the state's
        stamp, come in round 2); predicted like the state when the memory predicts.
    age : float
        How much older than the instant of use the state's stamp is [s] (0 when
        heard for this very instant); with prediction the state has been advanced
        over this age.
    source : {'heard', 'broadcast', 'state'}
        Rule 1, 2 or 3 of the module docstring.
    ahead : float
        Heard this instant: how far [s] the state was advanced (0 without
        prediction), over which its round-2 terms are to be advanced too.
    """

    neighbour: NeighbourState
    terms: SharedTerms | None
    age: float
    source: str
    ahead: float = 0.0


class NeighbourMemory:
    """Robot ``i``'s memory of the robots it may interact with.

    Parameters
    ----------
    pairs : dict
        ``{j: (a_ij, b_ij)}`` [m] of every robot ``i`` interacts with.
    hold_s : float
        How long [s] a silent neighbour is remembered (> 0).
    silent_s : float
        A neighbour whose latest broadcast is more than this [s] older than its
        latest relayed state counts as one whose controller is silent (rule 3).
    comm_radius : float
        ``Rc_i`` [m]: robot i hears a robot at most this far away (> 0).
    speed_bound : float, optional
        ``v_bound`` [m/s] of the range test (module docstring), > 0; default
        :data:`SPEED_BOUND_MPS`.
    predict : bool, optional
        Advance every state (and remembered terms) to the instant of use
        (module docstring); default False.

    Raises
    ------
    LawError
        If ``hold_s``, ``silent_s``, ``comm_radius`` or ``speed_bound`` is not a
        positive finite number.
    """

    def __init__(self, pairs, hold_s, silent_s, *, comm_radius, speed_bound=SPEED_BOUND_MPS,
                 predict=False):
        for name, value in (('hold_s', hold_s), ('silent_s', silent_s),
                            ('comm_radius', comm_radius), ('speed_bound', speed_bound)):
            if not (math.isfinite(value) and value > 0.0):
                raise LawError(f'{name} must be finite and > 0, got {value!r}')
        self._pairs = dict(pairs)
        self.hold_s = float(hold_s)
        self.silent_s = float(silent_s)
        self.comm_radius = float(comm_radius)
        self.speed_bound = float(speed_bound)
        self.predict = bool(predict)
        self._broadcast = {}    # j -> (t, RobotState, SharedTerms)
        self._state = {}        # j -> (t, RobotState)

    def has_pair(self, robot_id):
        """Whether ``robot_id`` is one of the robots this one has pair constants with."""
        return robot_id in self._pairs

    def hear_broadcast(self, t, state, terms):
        """Keep the broadcast of time ``t`` of robot ``terms.id`` if it is the newest."""
        j = terms.id
        if j in self._pairs and (j not in self._broadcast or t >= self._broadcast[j][0]):
            self._broadcast[j] = (t, state, terms)

    def hear_state(self, t, robot_id, state):
        """Keep the relayed state of time ``t`` of ``robot_id`` if it is the newest."""
        if robot_id in self._pairs and (robot_id not in self._state
                                        or t >= self._state[robot_id][0]):
            self._state[robot_id] = (t, state)

    def shift(self, shift_s):
        """The trial's time went back by ``shift_s`` [s] (a pause moved its start,
        :mod:`formation_common.trial_time`): every state held stands that much earlier
        on it. Left as they were, they would be ahead of every broadcast on the new
        time, which "newest only" would refuse for as long as the pause lasted, and
        the law would use the neighbours where they were before it."""
        self._broadcast = {j: (t - shift_s, state, terms)
                           for j, (t, state, terms) in self._broadcast.items()}
        self._state = {j: (t - shift_s, state) for j, (t, state) in self._state.items()}

    def select(self, t, own, heard_now=None):
        """The neighbours to use at time ``t``, by ascending id.

        Parameters
        ----------
        t : float
            The control instant [s].
        own : formation_controller.law.RobotState
            The robot's own state at ``t``: its position and speed for the range
            test, its position to skip those at least ``b_ij`` away.
        heard_now : dict, optional
            ``{j: (t_j, RobotState)}`` heard this instant (lockstep round 1), each
            with the stamp ``t_j`` it holds for (``t`` unless the link delays it);
            ids without pair constants are ignored.

        Returns
        -------
        tuple
            ``(known, forgotten)``: a list of :class:`Known`, and the ids forgotten
            at this call by the hold while still within ``b_ij`` (worth a log line;
            those forgotten by the range test are not: that is the paper's law).
        """
        heard_now = heard_now or {}
        known = []
        forgotten = []
        for j in sorted(set(heard_now) | set(self._broadcast) | set(self._state)):
            if j not in self._pairs:
                continue
            a, b = self._pairs[j]
            if j in heard_now:
                sent, state = heard_now[j]
                age = t - sent
                ahead = ahead_s(age, self.predict)
                known.append(Known(_neighbour(j, advance_state(state, ahead), a, b), None, age,
                                   'heard', ahead))
                continue
            entry = self._recall(t, j)
            newest = self._newest(j)
            if entry is None or not self.within_range(t, own, newest):
                if entry is None and not beyond_b(own.x, own.y, newest[1].x, newest[1].y, b):
                    forgotten.append(j)
                self._broadcast.pop(j, None)
                self._state.pop(j, None)
                continue
            sent, state, terms, source, state_sent = entry
            age = t - sent
            state = advance_state(state, ahead_s(t - state_sent, self.predict))
            terms = advance_terms(terms, ahead_s(age, self.predict))
            if beyond_b(own.x, own.y, state.x, state.y, b):
                continue
            known.append(Known(_neighbour(j, state, a, b), terms, age, source))
        return known, forgotten

    def within_range(self, t, own, newest):
        """Whether a neighbour whose newest known state is ``newest = (t_j, state)``
        cannot have left the range ``Rc_i`` of robot i (state ``own`` at ``t``) by
        ``t``: the range test of the module docstring (:func:`range_kept`)."""
        t_j, state = newest
        return range_kept(t, own.x, own.y, own.v, t_j, state.x, state.y, state.v,
                          self.speed_bound, self.comm_radius)

    def _recall(self, t, j):
        """``(terms' stamp, state, terms, source, state's stamp)`` of rules 2-3, or None
        (:func:`recall_rule`)."""
        bc, st = self._broadcast.get(j), self._state.get(j)
        rule = recall_rule(t, bc is not None, bc[0] if bc else 0.0, st is not None,
                           st[0] if st else 0.0, self.hold_s, self.silent_s, self.predict)
        if rule == RECALL_BROADCAST_RELAYED:
            return bc[0], st[1], bc[2], 'broadcast', st[0]
        if rule == RECALL_BROADCAST:
            return bc[0], bc[1], bc[2], 'broadcast', bc[0]
        if rule == RECALL_AT_REST:
            return st[0], st[1], terms_at_rest(j), 'state', st[0]
        return None

    def _newest(self, j):
        """``(t_j, RobotState)`` of the newest of j's broadcast and relayed state, or None."""
        latest = max((entry for entry in (self._broadcast.get(j), self._state.get(j)) if entry),
                     key=lambda entry: entry[0], default=None)
        return None if latest is None else latest[:2]


def _neighbour(j, state, a, b):
    return NeighbourState(j, state.x, state.y, state.phi, state.v, state.w, a, b)
