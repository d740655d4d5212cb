"""The controller side of one robot without ROS: :class:`ControllerRuntime`.

Everything the controller node decides is here: in lockstep the first valid value of
each input per period and when each phase of the law runs; in realtime a run of both
phases once per control period, on the first own state due (:meth:`ControllerRuntime.
due`); the neighbour memory (:mod:`formation_controller.neighbours`)
and prediction; the stop rules; and which command goes out (wheel torques, or the
kinematic command for the torque loop beside the motors). It is fed events
(:meth:`ControllerRuntime.handle`: ``(now, what, value)``) and returns what to send,
as plain values: the node (:mod:`formation_controller.node`) only decodes
messages, calls it and encodes what it returns, and the centralized simulation
(:mod:`formation_lab.simulation`) drives one runtime per robot with the same
events, so a lockstep trial equals it by construction.

Events (``what``, ``value``; ``now`` [s] is the receiver's clock where a rule needs
it, else ignored):

- ``'own'``: lockstep ``(t, RobotState)``, the own state of period ``t``; realtime
  ``(instant, stamp, RobotState)``: the trial time it holds for, the stamp it came
  with (what a command computed from it is stamped with; ``instant`` None before
  the trial's start is known: nothing runs);
- ``'reference'``: ``(t, ReferenceSample)``;
- ``'states'``: ``[(t_j, j, RobotState)]``, the relayed states of one bundle;
- ``'broadcasts'``: ``[(t_j, RobotState, (x_ref, y_ref), SharedTerms)]``;
- ``'tick'`` (realtime): ``None``; checks that own states still come.

What it returns, in the order to send: :class:`Broadcast`, :class:`WheelCommand`,
:class:`LoopCommand`, :class:`NoStateCommand`, :class:`Internals`, and besides them
:class:`Refusal` (an input refused, with the reason), :class:`Log` (what to say) and
:class:`Stopped` (every period the robot is commanded to stop, and why).

The stop rules (the safe actions of docs/faults.md): a neighbour within ``a_ij``
(the law cannot run), a law error, terms missing, a non-finite command or
estimate (the step is not taken: Theta_hat stays), or in realtime a reference older
than ``reference_timeout_s``: the stopping torques that bring v and w to zero (to the
loop at the robot: stand still), said once per episode of one kind. No own state for
``state_timeout_s`` (realtime): :class:`NoStateCommand`.
"""

import math
from dataclasses import dataclass

from formation_loops.kernel import kernel
from formation_common.period_grid import PeriodGrid
from formation_common.stamps import period_refusal, relayed_refusal
from formation_controller.law import ControlOutput, LawError, known_lyapunov_share
from formation_controller.prediction import advance_terms
from formation_loops.torque_loop import FormationTorqueLoop, command_values
from formation_loops.torque_law import stopping_torques

#: The kinematic command of a robot told to stand still: every value 0.
STAND_STILL = (0.0,) * len(FormationTorqueLoop.COMMAND_FIELDS)
MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class Broadcast:
    """The robot's broadcast of instant ``t``: its state, its reference ``q_id`` and
    its phase-1 terms."""
    t: float
    state: object
    reference: tuple
    shared: object


@dataclass(frozen=True)
class WheelCommand:
    """Wheel torques [N m] for the period from ``stamp``, with the kinematic layer's
    ``velocity`` ``(alpha_v, alpha_w)`` (what a velocity output sends)."""
    stamp: float
    tau_right: float
    tau_left: float
    velocity: tuple = (0.0, 0.0)


@dataclass(frozen=True)
class LoopCommand:
    """The set point of the torque loop beside the motors, holding from ``t``
    (:data:`FormationTorqueLoop.COMMAND_FIELDS`)."""
    t: float
    values: tuple


@dataclass(frozen=True)
class NoStateCommand:
    """Realtime, no fresh own state: zero torque (the robot coasts), the velocity set
    point (0, 0), or to the loop at the robot :data:`STAND_STILL`; stamped ``stamp``,
    that of the last command (a later stamp would make the robot refuse the law's
    next command as out of order)."""
    stamp: float


@dataclass(frozen=True)
class Internals:
    """One control instant's internals (the ``internals`` record)."""
    t: float
    local: object
    out: ControlOutput
    theta_hat_used: tuple
    lyapunov_share: float
    neighbour_age: float
    remembered: int


@dataclass(frozen=True)
class Refusal:
    """Input ``what`` refused: ``reason``."""
    what: str
    reason: str


@dataclass(frozen=True)
class Log:
    """A line to log: ``level`` is ``'info'``, ``'warning'`` or ``'error'``; ``t`` the
    instant it is about (None: now); ``throttle``: a line that may repeat every period,
    said at most every few seconds."""
    level: str
    text: str
    t: float | None = None
    throttle: bool = False


@dataclass(frozen=True)
class Stopped:
    """The robot was commanded to stop at ``t``: ``kind`` of stop and its ``detail``."""
    t: float
    kind: str
    detail: str


@dataclass(frozen=True)
class RuntimeConfig:
    """What a runtime needs beyond its law and memory.

    ``stopping`` is ``(L_diag, wheel radius r, half axle b)``, what the stopping
    torques need whichever law runs (a baseline knows none of them).
    """
    mode: str
    period: float
    at_robot: bool
    stopping: tuple
    reference_timeout_s: float = 0.5
    state_timeout_s: float = 0.5


@kernel
def all_finite(values):
    """Whether every number of ``values`` is finite: the rule a command and an
    estimate must meet to leave the controller."""
    for value in values:
        if not math.isfinite(value):
            return False
    return True


class ControllerRuntime:
    """One robot's controller side; see the module docstring.

    Parameters
    ----------
    law : formation_controller.law.RobotController or BaselineController
    memory : formation_controller.neighbours.NeighbourMemory
    config : RuntimeConfig

    Raises
    ------
    ValueError
        On a mode not in :data:`MODES`.
    """

    def __init__(self, law, memory, config):
        if config.mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {config.mode!r}')
        self.law = law
        self.memory = memory
        self.config = config
        self.reference_timeout_s = config.reference_timeout_s
        self.state_timeout_s = config.state_timeout_s
        #: Lockstep: the period being computed.
        self.k = 0
        #: Why the robot is stopped now (None while the law runs).
        self.stopped_reason = None
        #: The neighbours used at the last instant (:class:`neighbours.Known`).
        self.known = []
        self._violation = None
        self._local = None
        self._stores = {'own': {}, 'reference': {}, 'states': {}, 'broadcasts': {}}
        self._reference_received = None
        self._state_received = None
        self._latest_own = None
        self._grid = PeriodGrid(config.period)
        self._command_stamp = 0.0
        self._out = []

    def handle(self, now, what, value):
        """Take one event (module docstring); return what to send."""
        self._out = []
        if self.config.mode == 'lockstep':
            self._lockstep(what, value)
        else:
            self._realtime(now, what, value)
        return self._out

    def trial_time_moved(self, shift_s):
        """Realtime: the trial's start moved ``shift_s`` [s] later (a pause). The
        neighbours held, and the last set point sent to the loop at the robot (the
        time a stand-still without a state is stamped with), stand that much earlier
        on the trial's time; the reference's own time goes on from where it paused."""
        self.memory.shift(shift_s)
        if self.config.at_robot:
            self._command_stamp -= shift_s

    def reference_age(self, now):
        """Realtime: how long [s] before ``now`` the last reference arrived (None before
        the first)."""
        return None if self._reference_received is None else now - self._reference_received

    # Lockstep: the first valid value of each input per period; the phases once their
    # inputs are in.

    def _lockstep(self, what, value):
        period = self.config.period
        if what in ('own', 'reference'):
            t = value[0]
            refused = period_refusal(t, self.k, period)
            if refused:
                self._out.append(Refusal(what, refused))
                return
            if self._first_of_period(what, value[1]):
                self._step_lockstep()
        elif what in ('states', 'broadcasts'):
            # They may be old (a delayed link), never stamped after this period.
            refused = relayed_refusal([record[0] for record in value], self.k * period,
                                      0.5 * period)
            if refused:
                self._out.append(Refusal(what, refused))
                return
            # The relay completes a round only once this robot's own part of it is in
            # (its odometry, its broadcast), which comes after this controller finished
            # the previous period: a bundle always belongs to the current period, even
            # when its records are older (a delayed link) or absent (nobody heard).
            if self._first_of_period(what, value):
                self._step_lockstep()
        else:
            raise ValueError(f'lockstep has no event {what!r}')

    def _first_of_period(self, what, value):
        """Keep ``value`` as the current period's ``what`` unless it has one already; a
        different one is refused (which came from the trusted source cannot be told,
        and a later one must not replace what the law may already have used)."""
        store = self._stores[what]
        kept = store.get(self.k)
        if kept is None:
            store[self.k] = value
            return True
        if kept != value:
            self._out.append(Refusal(what, f'a second, different message for t = '
                                           f'{self.k * self.config.period:.3f} s '
                                           '(the first is kept)'))
        return False

    def _step_lockstep(self):
        """Advance the current period as far as what has arrived allows."""
        while True:
            k = self.k
            t = k * self.config.period
            own, ref = self._stores['own'].get(k), self._stores['reference'].get(k)
            if own is None or ref is None:
                return
            if self._local is None:
                if k not in self._stores['states']:
                    return
                heard = self._heard_now(self._stores['states'][k])
                self._local = self._phase1(t, own, ref, self._select(t, own, heard))
            if k not in self._stores['broadcasts']:
                return
            bundle = self._stores['broadcasts'][k]
            self._phase2(t, own, t, {shared.id: shared for _, _, _, shared in bundle})
            for sent, state, _, shared in bundle:
                self.memory.hear_broadcast(sent, state, shared)
            for store in self._stores.values():
                store.pop(k, None)
            self.k = k + 1
            self._local = None
            # The next period's own state may already be here: go on.

    def _heard_now(self, records):
        heard = {}
        for sent, j, state in records:
            if self.memory.has_pair(j):
                # A relayed stamp went through nanoseconds: the period's instant is
                # what it stands for, as everywhere in lockstep.
                heard[j] = (round(sent / self.config.period) * self.config.period, state)
            else:
                self._out.append(Log('warning', f'heard robot {j}, which has no pair '
                                                'constants: ignored', throttle=True))
        return heard

    # Realtime: both phases once per period, on the first own state due, with the
    # latest of the rest.

    def due(self, instant):
        """Realtime: whether the law runs on an own state that holds for ``instant``
        [s, trial time]: once per control period, on the first state due
        (:class:`formation_common.period_grid.PeriodGrid`), so a driver's odometry at
        200 Hz runs the law at the control rate, and the project's dynamics node,
        which publishes once per period, on every state."""
        return self._grid.due(instant)

    def _realtime(self, now, what, value):
        if what == 'own':
            instant, stamp, own = value
            self._state_received = now
            self._latest_own = (instant, stamp, own)
            if instant is not None and self.due(instant):
                self._step_realtime(now, instant, stamp, own)
        elif what == 'reference':
            self._reference_received = now
            self._stores['reference']['latest'] = value[1]
        elif what == 'states':
            for t_j, j, state in value:
                self.memory.hear_state(t_j, j, state)
        elif what == 'broadcasts':
            for sent, state, _, shared in value:
                self.memory.hear_broadcast(sent, state, shared)
        elif what == 'tick':
            self._check_own_state(now)
        else:
            raise ValueError(f'realtime has no event {what!r}')

    def _step_realtime(self, now, instant, stamp, own):
        ref = self._stores['reference'].get('latest')
        if ref is None:
            return
        if now - self._reference_received > self.reference_timeout_s:
            self._stop(instant, stamp, own, 'stale reference',
                       f'the reference is older than {self.reference_timeout_s:g} s')
            return
        # Neighbours are taken to the instant the own state holds for (predicted, or
        # state and terms from one broadcast, which hold for the same instant).
        self._local = self._phase1(instant, own, ref, self._select(instant, own, None))
        self._phase2(instant, own, stamp, {})
        self._local = None

    def _check_own_state(self, now):
        if self._state_received is None:
            return
        age = now - self._state_received
        if age <= self.state_timeout_s:
            return
        if self.stopped_reason != 'stale state':
            self._out.append(Log('error', f'no state of its own for {age:.3f} s '
                                          f'(state_timeout_s = {self.state_timeout_s:g}); '
                                          'commanding zero torque'))
            self.stopped_reason = 'stale state'
        self._out.append(NoStateCommand(self._command_stamp))

    # The law.

    def _select(self, t, own, heard):
        self.known, forgotten = self.memory.select(t, own, heard)
        for j in forgotten:
            self._out.append(Log('warning', f'robot {j} not heard for {self.memory.hold_s:g} s '
                                            'while within interaction distance: forgotten', t))
        return [kn.neighbour for kn in self.known]

    def _phase1(self, t, own, ref, neighbours):
        try:
            local = self.law.phase1(own, ref, neighbours)
            self._violation = None
        except ArithmeticError as err:
            # The law cannot run; the robot stops (phase 2), but still broadcasts the
            # terms it has without neighbours so the others' exchange goes on.
            self._violation = f'safety violation: {err}'
            local = self.law.phase1(own, ref, [])
        lx, ly = self.law.offset
        self._out.append(Broadcast(t, own, (ref.x + lx, ref.y + ly), local.shared))
        return local

    def _phase2(self, t, own, stamp, heard_terms):
        """Phase 2 at instant ``t`` with ``heard_terms`` ``{j: SharedTerms}`` of the
        neighbours heard now (remembered terms for the others); commands stamped
        ``stamp``."""
        local = self._local
        if self._violation is not None:
            self._stop(t, stamp, own, 'safety violation', self._violation)
            return
        at_robot = self.config.at_robot
        try:
            # Heard this instant: the round-2 terms, advanced like the state.
            terms = [kn.terms if kn.terms is not None else advance_terms(
                heard_terms[kn.neighbour.id], kn.ahead) for kn in self.known]
            if at_robot:
                command = self.law.kinematic(local, terms)
                used = (0.0,) * 6
                out = ControlOutput(
                    tau_right=0.0, tau_left=0.0, theta_hat_dot=used, alpha_w=command.alpha_w,
                    alpha_w_dot=command.alpha_w_dot, kappa=command.kappa,
                    varpi_e=(own.v - command.alpha_v, own.w - command.alpha_w))
            else:
                out, used = self.law.phase2(local, terms, self.config.period)
        except KeyError as err:
            self._stop(t, stamp, own, 'missing terms',
                       f'no terms from neighbour {err.args[0]} this period')
            return
        except LawError as err:
            self._stop(t, stamp, own, 'law error', str(err))
            return
        sent = command_values(command) if at_robot else (
            out.tau_right, out.tau_left, local.shared.alpha_v, out.alpha_w)
        if not all_finite((*sent, *self.law.theta_hat)):
            # Never to the robot (the law met an absurd state or terms, or diverged), and
            # the estimate stays the one it had: the step is not taken.
            if not at_robot:
                self.law.theta_hat = used
            self._stop(t, stamp, own, 'law error',
                       f'the law gave a non-finite command {sent} or estimate')
            return
        if self.stopped_reason is not None:
            self._out.append(Log('info', 'law running again'))
            self.stopped_reason = None
        if at_robot:
            self._send(LoopCommand(t, sent))
        else:
            self._send(WheelCommand(stamp, out.tau_right, out.tau_left,
                                    (local.shared.alpha_v, out.alpha_w)))
        age = max((kn.age for kn in self.known), default=0.0)
        remembered = sum(kn.source != 'heard' for kn in self.known)
        self._out.append(Internals(t, local, out, used, known_lyapunov_share(local), age,
                                   remembered))

    def _send(self, command):
        self._command_stamp = command.t if isinstance(command, LoopCommand) else command.stamp
        self._out.append(command)

    def _stop(self, t, stamp, own, kind, detail):
        """Command the stopping torques (to the loop at the robot: stand still); say
        so once per episode of one ``kind``."""
        if kind != self.stopped_reason:
            self._out.append(Log('error', f'{detail}; commanding v, w -> 0', t))
            self.stopped_reason = kind
        self._out.append(Stopped(t, kind, detail))
        if self.config.at_robot:
            self._send(LoopCommand(t, STAND_STILL))
            return
        gains, r, b = self.config.stopping
        self._send(WheelCommand(stamp, *stopping_torques(own.v, own.w, gains, r, b)))
