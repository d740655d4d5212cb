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

A remembered neighbour is also forgotten as soon as its last known position is at
least ``b_ij`` away: its potential and every derivative the law uses are exactly
zero there, so dropping it changes nothing, whereas keeping a robot that merely
left the radio range would keep a ghost. Forgetting one within ``b_ij`` after
``hold_s`` is the single remaining switch, and it is logged by the nodes.

With ``predict`` on, every state used is first advanced from its stamp to the
instant of use along the neighbour's own ``v, w``
(:func:`formation_controller.prediction.advance_state`, over at most
:data:`~formation_controller.prediction.HORIZON_S`), and a remembered broadcast's
terms by their rates: the hold and the ``b_ij`` test above then work on the
predicted state. A state heard for this very instant is used as it is. Rule 2 then
takes the neighbour's state from its latest relayed state when that is newer than
its latest broadcast (realtime: the dynamics node's odometry, relayed every period,
is fresher than what the controller last broadcast, and it still moves when the
controller stalls and the robot brakes); the terms stay the broadcast's, each
advanced from its own stamp. Without prediction state and terms come from the same
broadcast, so that they hold for the same instant.
"""

import math
from dataclasses import dataclass

from formation_controller.law import LawError, NeighbourState, SharedTerms
from formation_controller.prediction import HORIZON_S, advance_state, advance_terms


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
    predict : bool, optional
        Advance every state (and remembered terms) to the instant of use
        (module docstring); default False.

    Raises
    ------
    LawError
        If ``hold_s`` or ``silent_s`` is not a positive finite number.
    """

    def __init__(self, pairs, hold_s, silent_s, predict=False):
        for name, value in (('hold_s', hold_s), ('silent_s', silent_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise LawError(f'{name} must be finite and > 0, got {value!r}')
        self._pairs = dict(pairs)
        self.hold_s = float(hold_s)
        self.silent_s = float(silent_s)
        self.predict = bool(predict)
        self._broadcast = {}    # j -> (t, RobotState, SharedTerms)
        self._state = {}        # j -> (t, RobotState)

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

    def select(self, t, own_xy, heard_now=None):
        """The neighbours to use at time ``t``, by ascending id.

        Parameters
        ----------
        t : float
            The control instant [s].
        own_xy : tuple of float
            The robot's own position [m], to forget those at least ``b_ij`` away.
        heard_now : dict, optional
            ``{j: (t_j, RobotState)}`` heard this instant (lockstep round 1), each
            with the stamp ``t_j`` it holds for (``t`` unless the link delays it);
            ids without pair constants are ignored.

        Returns
        -------
        tuple
            ``(known, forgotten)``: a list of :class:`Known`, and the ids forgotten
            at this call while still within ``b_ij`` (worth a log line).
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
                ahead = self._ahead(age)
                known.append(Known(_neighbour(j, advance_state(state, ahead), a, b), None, age,
                                   'heard', ahead))
                continue
            entry = self._recall(t, j)
            if entry is None:
                last = self._last_position(j)
                if last is not None and math.dist(own_xy, last) < b:
                    forgotten.append(j)
                self._broadcast.pop(j, None)
                self._state.pop(j, None)
                continue
            sent, state, terms, source, state_sent = entry
            age = t - sent
            state = advance_state(state, self._ahead(t - state_sent))
            terms = advance_terms(terms, self._ahead(age))
            if math.dist(own_xy, (state.x, state.y)) >= b:
                continue
            known.append(Known(_neighbour(j, state, a, b), terms, age, source))
        return known, forgotten

    def _ahead(self, age):
        """How far [s] to advance what is ``age`` old: up to the horizon, if predicting."""
        return min(age, HORIZON_S) if self.predict else 0.0

    def _recall(self, t, j):
        """``(terms' stamp, state, terms, source, state's stamp)`` of rules 2-3, or None."""
        bc, st = self._broadcast.get(j), self._state.get(j)
        bc_ok = bc is not None and t - bc[0] <= self.hold_s
        st_ok = st is not None and t - st[0] <= self.hold_s
        if bc_ok and (not st_ok or st[0] - bc[0] <= self.silent_s):
            if self.predict and st_ok and st[0] > bc[0]:
                return bc[0], st[1], bc[2], 'broadcast', st[0]
            return bc[0], bc[1], bc[2], 'broadcast', bc[0]
        if st_ok:
            return st[0], st[1], terms_at_rest(j), 'state', st[0]
        return None

    def _last_position(self, j):
        latest = max((entry for entry in (self._broadcast.get(j), self._state.get(j)) if entry),
                     key=lambda entry: entry[0], default=None)
        return None if latest is None else (latest[1].x, latest[1].y)


def _neighbour(j, state, a, b):
    return NeighbourState(j, state.x, state.y, state.phi, state.v, state.w, a, b)
