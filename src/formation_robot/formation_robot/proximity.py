"""A robot's own proximity stop, from the neighbour states it hears:
:class:`ProximityStop`.

The robot side holds it as a robot's bumper or lidar stop works: independent of the
law and of the central collision monitor, on nothing but the robot's own state and
the relayed states of its neighbours (``radio/neighbour_states``). It engages when a
neighbour is closer than

    a_ij + margin_m + |v_j| * age + (|v_i| + |v_j|) * reaction_s

(``age``: how old the neighbour's state is; the robot's own is current), so that
what the neighbour may have moved since it was heard, and both while the robot
reacts, is inside the bound; and releases once every neighbour is ``release_m`` beyond it. A
neighbour not heard for ``forget_s`` is forgotten (it left the radio range, which
is far beyond ``a_ij``). With the defaults it never engages in the shipped
scenarios' nominal runs: in the centralized simulation their closest approach is
0.64 m beyond ``a_ij`` (sparse5_circle, t = 6.6 s, both robots at 0.8 m/s: a bound
of 0.21 m beyond ``a_ij`` with a state 0.04 s old), and no pair comes within 0.43 m
of its bound; there, it takes neighbour states over half a second old to engage
it. Two robots closing at 2 m/s each, with a state 0.04 s old, are stopped 0.38 m
beyond ``a_ij``.

Nothing here imports rclpy.
"""

import math
from dataclasses import dataclass

#: The stop gate's name of this stop (:meth:`formation_robot.robot_side.RobotSide.stop`).
PROXIMITY_SOURCE = 'proximity stop'


@dataclass(frozen=True)
class ProximitySettings:
    """The stop's constants (the robot side's ``proximity.*`` parameters)."""

    margin_m: float = 0.1
    reaction_s: float = 0.05
    release_m: float = 0.1
    forget_s: float = 1.0

    def __post_init__(self):
        for name in ('margin_m', 'reaction_s', 'release_m', 'forget_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'proximity.{name} must be a finite number >= 0, got {value!r}')


class ProximityStop:
    """One robot's proximity stop; see the module docstring.

    Parameters
    ----------
    a_m : dict
        ``{neighbour id: a_ij}`` [m], the distance at which the pair's potential is
        infinite (the law's ``pairs``); a robot not in it is never a neighbour.
    settings : ProximitySettings

    Attributes
    ----------
    engaged : str or None
        Why the stop holds (the neighbour, its distance and the bound), or None.
    last : str or None
        Why it last engaged (kept after it released), or None if it never did.
    """

    def __init__(self, a_m, settings=ProximitySettings()):
        self.a_m = dict(a_m)
        self.settings = settings
        self.engaged = None
        self.last = None
        self._heard = {}

    def hear(self, t, rid, x, y, v):
        """Neighbour ``rid`` was at ``(x, y)`` [m] at speed ``v`` [m/s] at trial time
        ``t`` [s]; an older state than the one held is ignored."""
        if rid not in self.a_m or not all(math.isfinite(value) for value in (t, x, y, v)):
            return
        held = self._heard.get(rid)
        if held is None or t >= held[0]:
            self._heard[rid] = (t, x, y, v)

    def shift(self, shift_s):
        """The trial's time went back by ``shift_s`` [s] (a pause moved its start):
        the states held stand that much earlier on it."""
        self._heard = {rid: (t - shift_s, *rest) for rid, (t, *rest) in self._heard.items()}

    def hear_states(self, records):
        """Take relayed ``[(t, id, state)]`` (``state`` with ``x``, ``y``, ``v``)."""
        for t, rid, state in records:
            self.hear(t, rid, state.x, state.y, state.v)

    def check(self, now, x, y, v):
        """At trial time ``now`` [s], with the robot at ``(x, y)`` at speed ``v``:
        ``(engaged, line)``, ``line`` saying why it engaged or that it released when
        that changed (else None)."""
        s = self.settings
        nearest = None
        for rid, (t, xj, yj, vj) in list(self._heard.items()):
            age = now - t
            if age > s.forget_s:
                del self._heard[rid]
                continue
            bound = (self.a_m[rid] + s.margin_m + abs(vj) * max(age, 0.0)
                     + (abs(v) + abs(vj)) * s.reaction_s)
            slack = math.hypot(x - xj, y - yj) - bound
            if nearest is None or slack < nearest[0]:
                nearest = (slack, rid, bound, age)
        if self.engaged is None:
            if nearest is not None and nearest[0] < 0.0:
                slack, rid, bound, age = nearest
                self.engaged = (f'robot {rid} at {bound + slack:.3f} m, inside {bound:.3f} m '
                                f'(a_ij {self.a_m[rid]:g} m, its state {age:.3f} s old) at '
                                f't = {now:.3f} s')
                self.last = self.engaged
                return True, f'proximity stop: {self.engaged}'
            return False, None
        if nearest is None or nearest[0] > s.release_m:
            self.engaged = None
            return False, 'proximity stop released: every neighbour is clear'
        return True, None


def hold(proximity, side, now, x, y, v):
    """Check ``proximity`` at trial time ``now`` on the robot at ``(x, y)``, speed
    ``v``, and hold or release it in the stop gate of ``side`` (a
    :class:`~formation_robot.robot_side.RobotSide`); the ``(level, line)`` to say."""
    engaged, line = proximity.check(now, x, y, v)
    said = [] if line is None else [('error' if engaged else 'warning', line)]
    gate = side.stop(PROXIMITY_SOURCE, engaged)
    if gate is not None:
        said.append(gate)
    return said


def move_trial_time(side, proximity, shift_s):
    """The trial's start moved ``shift_s`` [s] later (a pause): what the robot side
    ``side`` and its ``proximity`` stop (None: none) hold on the trial's time moves
    that much earlier."""
    side.trial_time_moved(shift_s)
    if proximity is not None:
        proximity.shift(shift_s)
