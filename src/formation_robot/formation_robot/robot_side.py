"""What happens beside a robot's motors, without ROS: :class:`RobotSide`.

The rules between a controller's commands and the wheels, the same for a simulated
robot and a real one: a command in order or refused (lockstep: stamped for the
period now; realtime: not older than the last accepted, not ahead of it by more
than :data:`formation_common.stamps.AHEAD_LIMIT_S` plus the time since), the
sanity bound on wheel torques and a robot-side loop's own bounds on its set point
(:mod:`formation_robot.command_guard`: the last accepted command holds instead while
fresh), command freshness (realtime: ``timeout_periods`` periods, then the stale
action: zero torque, or the loop brakes v and w to zero), the stop gate (a stop on
``safety_stop`` or ``/e_stop`` outranks every command until every one is released)
and the brake for good once a second publisher was seen on the command topic, or
once the hosted loop's own torques went beyond the sanity bound (the loop diverged:
its brake, held to the bound, never its torques, reaches the motors from then on).

What it gives is a :class:`Drive` for each period: constant wheel torques, or the
hosted :class:`~formation_loops.robot_loop.RobotLoop`'s torques (or its brake),
consulted every substep on the robot's own state. The dynamics node
(:mod:`robot_sim_node.sim_node`) applies it to its physics, and the centralized
simulation does the same with the same object in lockstep; the ``robot_side`` node
(:mod:`formation_robot.node`) writes it to a real robot's ros2_control controller.

Lockstep: :meth:`RobotSide.command` returns the drive of the period now once its
command (accepted or refused) has come, and :meth:`RobotSide.advanced` moves to the
next period. Realtime: commands are kept as they come and :meth:`RobotSide.drive`
says at each period what to apply now.
"""

import math
from dataclasses import dataclass
from typing import Callable

from formation_loops.kernel import kernel
from formation_loops.robot_loop import RobotLoopError
from formation_common.stamps import ahead_refusal
from formation_robot.command_guard import COMMAND_TIMEOUT_PERIODS, HeldCommand, torque_refusal

MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class Drive:
    """What the motors get over one period: constant ``torques`` ``(right, left)``
    [N m], or ``loop``, called as ``loop(t, LoopState)`` every substep; ``stopping``:
    it is the stop action (no fresh command, a stop, the brake for good), not a
    command."""
    torques: tuple = None
    loop: Callable = None
    stopping: bool = False


#: No torque: the robot coasts down under its damping.
COAST = Drive(torques=(0.0, 0.0), stopping=True)


class RobotSide:
    """One robot's motor side; see the module docstring.

    Parameters
    ----------
    mode : {'lockstep', 'realtime'}
    period : float
        The control period [s].
    sanity_bound : float
        The per-wheel torque sanity bound [N m] (checked by the caller:
        :func:`formation_robot.command_guard.check_sanity_bound`).
    timeout_periods : int
        Realtime: how many periods a command stays fresh; lockstep: how many periods
        the last accepted command stands in for refused ones.
    loop : formation_loops.robot_loop.RobotLoop, optional
        The loop beside the motors the set points are for (None: wheel torques).

    Attributes
    ----------
    k : int
        The period now (lockstep: the one whose command is awaited).
    stopped_by : set of str
        The stop topics holding the robot stopped.
    braking : bool
        A second publisher was seen on the command topic, or the loop diverged: the
        robot brakes for good.
    diverged : str or None
        Why the loop's torques were refused (they went beyond the sanity bound).
    coasting : bool
        Realtime: the command is stale (or none came yet) and the stale action applies.
    """

    def __init__(self, mode, period, sanity_bound, timeout_periods=COMMAND_TIMEOUT_PERIODS,
                 loop=None):
        if mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
        self.mode = mode
        self.period = period
        self.sanity_bound = sanity_bound
        self.loop = loop
        self.k = 0
        self.stopped_by = set()
        self.braking = False
        self.diverged = None
        self._diverged_told = False
        self.coasting = False
        self._held = HeldCommand(timeout_periods)
        self._latest = None
        self._command_t = None
        self._received = None

    @property
    def timeout_periods(self):
        return self._held.timeout_periods

    @timeout_periods.setter
    def timeout_periods(self, periods):
        self._held.timeout_periods = periods

    @property
    def stale_action(self):
        """What the robot does without a fresh command, in words."""
        return 'zero torque, coasting' if self.loop is None else 'the loop brakes v and w to zero'

    # Commands.

    def command(self, now, t, value, at=None):
        """A command stamped ``t`` [s] arrived at ``now`` [s, the receiver's clock]:
        ``value`` is ``(tau_right, tau_left)`` without a loop, the loop's set point
        with one, which the loop takes at its own time ``at`` (None: ``t``).

        Returns
        -------
        refusal : str or None
            Why it was refused (with what the robot does instead), or None.
        drive : Drive or None
            Lockstep: the period's drive, once its command came (accepted, or refused
            while in order); realtime: None (see :meth:`drive`).
        """
        if self.mode == 'lockstep':
            stamped = round(t / self.period)
            if stamped != self.k:
                return (f'command for t = {t:.3f} s, but the period now is '
                        f't = {self.k * self.period:.3f} s'), None
        else:
            refused = self._out_of_order(now, t)
            if refused:
                return refused, None
        refused = self._unusable(t, value, at)
        if refused:
            return self._refused(refused)
        accepted = value if self.loop is None else True
        if self.mode == 'lockstep':
            self._held.accept(self.k, accepted)
            return None, self._gated(accepted)
        self._latest = accepted
        self._command_t = t
        self._received = now
        return None, None

    def trial_time_moved(self, shift_s):
        """Realtime: the trial's start moved ``shift_s`` [s] later (a pause): the last
        command's stamp stands that much earlier, so the commands on the new time are
        in order with it (the loop keeps its own time, which a pause does not move)."""
        if self._command_t is not None:
            self._command_t -= shift_s

    def _out_of_order(self, now, t):
        if self._command_t is None:
            return None
        if t < self._command_t:
            return f'stamp t = {t:.3f} s is older than the last, {self._command_t:.3f} s'
        return ahead_refusal(t, self._command_t, now - self._received)

    def _unusable(self, t, value, at):
        """Why an in-order command cannot be used (the torques' sanity bound, the
        loop's own bounds), or None; a loop takes a usable set point here."""
        if self.loop is None:
            return torque_refusal(self.sanity_bound, *value)
        try:
            self.loop.set_command(t if at is None else at, value)
        except RobotLoopError as err:
            # The loop keeps the set point it had.
            return str(err)
        return None

    def _refused(self, reason):
        if self.mode != 'lockstep':
            return f'{reason}; the last accepted command holds while fresh', None
        held = self._held.at(self.k)
        action = ('the last accepted command holds' if held is not None else
                  f'no fresh command: {"zero torque" if self.loop is None else "the loop brakes"}')
        return f'{reason}; {action}', self._gated(held if held is not None else None)

    def drive_of_period(self, k):
        """Lockstep: the drive of period ``k`` without a new command: the last
        accepted while fresh, else the stale action."""
        return self._gated(self._held.at(k))

    def advanced(self):
        """The period now was applied: move to the next."""
        self.k += 1

    def drive(self, now):
        """Realtime: what to apply from ``now`` [s, the clock of :meth:`command`], and
        ``(level, line)`` to log when the command went stale or fresh again (else
        None)."""
        fresh = (self._received is not None and
                 now - self._received <= self.timeout_periods * self.period)
        said = None
        if fresh == self.coasting and self._received is not None:
            said = (('info', 'commands fresh again') if fresh else
                    ('warning', f'no command for {self.timeout_periods * self.period:.3f} s: '
                                f'{self.stale_action}'))
            self.coasting = not fresh
        return self._gated(self._latest if fresh else None), said

    def stop_drive(self):
        """The drive of the stop action: zero torque, or the loop's brake."""
        return self._gated(None)

    def _gated(self, command):
        """The drive of ``command`` (the torques, True: the loop's set point, None:
        none fresh) through the stop gate and the brake for good."""
        if command is None or self.braking or self.stopped_by:
            return COAST if self.loop is None else Drive(loop=self._brake, stopping=True)
        return Drive(torques=command) if self.loop is None else Drive(loop=self._torques)

    def _torques(self, t, state):
        """The loop's torques at ``t`` on ``state``; beyond the sanity bound (the loop
        diverged: a delay beyond its margin, a state that jumped), its brake, and the
        brake for good from then on (:attr:`diverged` says why)."""
        torques = self.loop.torques(t, state)
        refused = torque_refusal(self.sanity_bound, *torques)
        if refused is None:
            return torques
        self.braking = True
        self.diverged = f'the loop diverged at t = {t:.3f} s ({refused}): it brakes for good'
        return self._brake(t, state)

    def divergence_news(self):
        """``('error', line)`` the first time after the loop diverged, else None."""
        if self.diverged is None or self._diverged_told:
            return None
        self._diverged_told = True
        return 'error', self.diverged

    def _brake(self, t, state):
        """The loop's brake, held to the sanity bound."""
        return bounded_brake(self.sanity_bound, *self.loop.brake(t, state))

    # The stop gate.

    def stop(self, source, engaged):
        """A stop (``engaged`` True) or its release on ``source``; returns
        ``(level, line)`` to log when it changed anything, else None."""
        if engaged == (source in self.stopped_by):
            return None
        if engaged:
            self.stopped_by.add(source)
            action = 'zero torque' if self.loop is None else 'the loop brakes v and w to zero'
            return 'error', (f'STOPPED by {source}: {action}, whatever is commanded, until it '
                         'is released')
        self.stopped_by.discard(source)
        rest = (f'still stopped by {", ".join(sorted(self.stopped_by))}' if self.stopped_by
                else 'commands are applied again')
        return 'warning', f'{source} released; {rest}'


@kernel
def bounded_brake(bound, tau_right, tau_left):
    """Kernel: a loop's brake torques [N m] held to the sanity ``bound``, a non-finite
    one made 0."""
    right = max(-bound, min(bound, tau_right)) if math.isfinite(tau_right) else 0.0
    left = max(-bound, min(bound, tau_left)) if math.isfinite(tau_left) else 0.0
    return right, left
