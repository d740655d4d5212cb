"""What a robot applies when a command is refused: the per-wheel sanity bound on wheel
torques and the rule of the last accepted command, shared by the dynamics node and the
centralized simulation so that lockstep still equals it bit for bit.

``torque_limit_nm`` is the physical limit: a torque beyond it is clipped, as a motor
saturates. The sanity bound is well above it and above anything the paper's law
commands: a wheel torque beyond it is not a torque the law meant but garbage (an
overflow, a stranger's message, a law fed inconsistent information), and it is
refused, never clipped and never integrated. The robot then applies the last command
it accepted, for as long as that is at most ``timeout_periods`` periods old, and then
its stale-command action (zero torque; with a loop beside the motors, the loop brakes).

The sanity test itself is a kernel (:func:`torques_sane`, :mod:`formation_loops.kernel`),
which the fast study engine calls too.

The module imports neither rclpy nor message types.
"""

import math

from formation_loops.kernel import kernel

#: The default sanity bound of a wheel torque [N m]. The paper's law, in every
#: shipped scenario run by the centralized simulation, peaks at 504 N m
#: (sparse5_circle, t = 0) and the single-rate workaround commands 1164 N m (which its
#: 40 N m limit then clips); runs of the suite that diverge command up to 91,469 N m in
#: the period the divergence check catches (docs/faults.md). At the bound, one period
#: of 10 ms takes a robot at rest to a few km/s: absurd, but still finite, so the
#: divergence check, not a non-finite state, ends such a run.
TORQUE_SANITY_BOUND_NM = 1e6
#: The default, in lockstep and in the centralized simulation, of how many periods in
#: a row the last accepted command stands in for refused ones (``command_timeout_periods``).
COMMAND_TIMEOUT_PERIODS = 10
#: The default, in realtime, of how many control periods a command stays fresh: older,
#: the robot brakes (with a loop beside the motors) or coasts. Tied to the period, so
#: that a controller starved of CPU stops its robot within a few of its periods
#: instead of letting it run on one old set point: 4 periods is the loop's
#: first-order hold (2 periods) and 2 more of lateness (at 50 Hz, 80 ms; the longest
#: gap between two law instants measured beside a busy process was 0.05 s,
#: docs/real_robot.md).
REALTIME_TIMEOUT_PERIODS = 4


def timeout_periods(mode, periods=0):
    """How many periods a command stays fresh in ``mode``: ``periods``, or with 0 the
    mode's default (:data:`COMMAND_TIMEOUT_PERIODS` in lockstep,
    :data:`REALTIME_TIMEOUT_PERIODS` in realtime)."""
    if periods:
        return periods
    return REALTIME_TIMEOUT_PERIODS if mode == 'realtime' else COMMAND_TIMEOUT_PERIODS


@kernel
def torque_sane(bound, tau):
    """Kernel: whether the wheel torque ``tau`` [N m] is within the sanity ``bound``
    [N m] (a non-finite torque is beyond every bound)."""
    return abs(tau) <= bound


@kernel
def torques_sane(bound, tau_right, tau_left):
    """Kernel: whether neither wheel torque [N m] is beyond the sanity ``bound``."""
    return torque_sane(bound, tau_right) and torque_sane(bound, tau_left)


def torque_refusal(bound, tau_right, tau_left):
    """Why the wheel torques ``(tau_right, tau_left)`` [N m] are refused under the
    sanity ``bound`` [N m] (:func:`torques_sane`), or None if neither is beyond it."""
    if torques_sane(bound, tau_right, tau_left):
        return None
    wheel, tau = (('right', tau_right) if not torque_sane(bound, tau_right)
                  else ('left', tau_left))
    return f'{wheel} wheel torque {tau:.6g} N m is beyond the sanity bound of {bound:g} N m'


def check_sanity_bound(bound, torque_limit=None):
    """The sanity ``bound`` [N m] as a float, after checking it is a finite number > 0
    and above the physical ``torque_limit`` [N m] (None: no limit).

    Raises
    ------
    ValueError
        Otherwise, with the reason.
    """
    if isinstance(bound, bool) or not isinstance(bound, (int, float)) or \
            not (math.isfinite(bound) and bound > 0.0):
        raise ValueError(f'the torque sanity bound must be a finite number > 0, got {bound!r}')
    if torque_limit is not None and not bound > torque_limit:
        raise ValueError(f'the torque sanity bound ({bound:g} N m) must be above the torque '
                         f'limit ({torque_limit:g} N m), which clips what is below it')
    return float(bound)


class HeldCommand:
    """The command a robot holds in each period of a lockstep trial (and of the
    centralized simulation): the last one accepted, while it is at most
    ``timeout_periods`` periods old.

    Parameters
    ----------
    timeout_periods : int
        How many periods after the one it was accepted for a command still holds.

    Attributes
    ----------
    timeout_periods : int
    """

    def __init__(self, timeout_periods=COMMAND_TIMEOUT_PERIODS):
        self.timeout_periods = timeout_periods
        self._value = None
        self._k = None

    def accept(self, k, value):
        """Hold ``value``, accepted for period ``k``, from now on."""
        self._value = value
        self._k = k

    def at(self, k):
        """The command to apply in period ``k``: the last accepted, or None before any
        and once it is more than :attr:`timeout_periods` periods old (stale,
        :func:`command_fresh`)."""
        if self._k is None or not command_fresh(True, self._k, k, self.timeout_periods):
            return None
        return self._value


@kernel
def command_fresh(accepted, k_accepted, k, timeout_periods):
    """Kernel: whether a command accepted (``accepted``, bool) for period ``k_accepted``
    still holds in period ``k``: at most ``timeout_periods`` periods old."""
    return accepted and k - k_accepted <= timeout_periods
