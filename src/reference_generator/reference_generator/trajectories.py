"""Common reference trajectories q_od(t) and the quantities the control law needs.

Each trajectory gives its position and first three time derivatives analytically;
:meth:`Trajectory.sample` turns them into the heading ``phi_od``, the speed ``u_od``
and their first two derivatives (design/control_law.md, section 4). Everything is
plain ``math`` on Python floats, so a sample is cheap and bit-for-bit reproducible.

This module must stay free of ROS imports: the controller, the simulator and the
tests all use it directly.
"""

import abc
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from formation_common.values import ReferenceSample

Vector = tuple[float, float]


class TrajectoryError(ValueError):
    """Invalid trajectory parameters, or a speed that can reach zero (Assumption 1, item 5)."""


class Trajectory(abc.ABC):
    """A planar reference ``q_od(t)`` whose speed stays bounded away from zero."""

    @abc.abstractmethod
    def derivatives(self, t: float) -> tuple[Vector, Vector, Vector, Vector]:
        """Position and its first three derivatives, analytic.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        tuple
            ``(q, q_dot, q_ddot, q_dddot)``, each an ``(x, y)`` pair.
        """

    @property
    @abc.abstractmethod
    def max_speed(self) -> float:
        """``sup_t |q_dot|`` [m/s], analytic (it sets the k0 bound (26))."""

    @property
    @abc.abstractmethod
    def min_speed(self) -> float:
        """``inf_t |q_dot|`` [m/s], analytic and > 0."""

    def sample(self, t: float) -> ReferenceSample:
        """Evaluate the reference, its heading and its speed at ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        ReferenceSample
            With ``phi_dot = (v x a) / u^2``, ``u_dot = (v . a) / u`` and their
            exact derivatives ``phi_ddot``, ``u_ddot``.

        Notes
        -----
        Writing the acceleration in the path frame, ``a = u_dot T + u phi_dot N``,
        differentiating once more gives

            phi_ddot = (v x j) / u^2 - 2 phi_dot u_dot / u
            u_ddot   = (v . j) / u + u phi_dot^2

        which are the derivatives of the two quotients but divide by ``u^2`` at
        most (no ``u^4`` to underflow) and have no cancelling ``|a|^2 - u_dot^2``.
        """
        (x, y), (vx, vy), (ax, ay), (jx, jy) = self.derivatives(t)
        u = math.hypot(vx, vy)
        u2 = u * u
        phi_dot = (vx * ay - vy * ax) / u2
        u_dot = (vx * ax + vy * ay) / u
        phi_ddot = (vx * jy - vy * jx) / u2 - 2.0 * phi_dot * u_dot / u
        u_ddot = (vx * jx + vy * jy) / u + u * phi_dot * phi_dot
        phi = math.atan2(vy, vx)
        if phi == -math.pi:
            # atan2 gives -pi for vy == -0.0; the documented range is (-pi, pi].
            phi = math.pi
        return ReferenceSample(t, x, y, vx, vy, ax, ay, jx, jy,
                               phi, phi_dot, phi_ddot, u, u_dot, u_ddot)


def _real(name: str, value: Any) -> float:
    # bool is an int subclass, but `speed: true` in a YAML file is a mistake, not 1.0.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TrajectoryError(f'{name} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise TrajectoryError(f'{name} must be finite, got {value!r}')
    return value


def _pair(name: str, value: Any) -> Vector:
    # A str is a Sequence too; '12' must not pass as the pair (1, 2).
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise TrajectoryError(f'{name} must be a list [x, y] of two numbers, got {value!r}')
    if len(value) != 2:
        raise TrajectoryError(f'{name} must have length 2, got {len(value)}: {value!r}')
    return (_real(f'{name}[0]', value[0]), _real(f'{name}[1]', value[1]))


def _positive(name: str, value: Any) -> float:
    value = _real(name, value)
    if not value > 0.0:
        raise TrajectoryError(f'{name} must be > 0, got {value!r}')
    return value


def _check_speed_range(owner: Trajectory, hint: str, *magnitudes: float) -> None:
    """Refuse a speed that reaches zero, or derivatives too large for a float.

    ``sample`` divides by ``u^2``, so the test is on ``min_speed**2``: a speed
    that is positive but squares to zero is as fatal as a zero speed.
    ``magnitudes`` bound the derivatives beyond the velocity (with ``max_speed``
    and the finite parameters, they bound every term ``derivatives`` returns).
    """
    name = type(owner).__name__
    if not owner.min_speed * owner.min_speed > 0.0:
        raise TrajectoryError(
            f'{name}: Assumption 1.5: the reference speed |q_od_dot| must stay > 0, '
            f'but its minimum is {owner.min_speed!r} ({hint})')
    if not all(math.isfinite(m) for m in (owner.max_speed * owner.max_speed, *magnitudes)):
        raise TrajectoryError(f'{name}: parameters so large that the derivatives overflow')


@dataclass(frozen=True)
class Circle(Trajectory):
    """``q = c + r [cos wt, sin wt]`` with ``w = speed / r``.

    Parameters
    ----------
    center : (float, float)
        Centre ``c`` [m].
    radius : float
        Radius ``r > 0`` [m].
    speed : float
        Signed speed along the circle [m/s], nonzero; negative runs clockwise.
    """

    center: Vector
    radius: float
    speed: float
    _omega: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'center', _pair('Circle center', self.center))
        object.__setattr__(self, 'radius', _positive('Circle radius', self.radius))
        object.__setattr__(self, 'speed', _real('Circle speed', self.speed))
        object.__setattr__(self, '_omega', self.speed / self.radius)
        # |q_ddot| = |speed w| lies between |speed| and |q_dddot| = |speed w^2|.
        _check_speed_range(self, 'speed must be nonzero', self.speed * self._omega * self._omega)

    def derivatives(self, t: float) -> tuple[Vector, Vector, Vector, Vector]:
        w = self._omega
        r = self.radius
        c = math.cos(w * t)
        s = math.sin(w * t)
        rw = r * w
        rw2 = rw * w
        rw3 = rw2 * w
        return ((self.center[0] + r * c, self.center[1] + r * s),
                (-rw * s, rw * c),
                (-rw2 * c, -rw2 * s),
                (rw3 * s, -rw3 * c))

    @property
    def max_speed(self) -> float:
        return abs(self.speed)

    @property
    def min_speed(self) -> float:
        return abs(self.speed)


@dataclass(frozen=True)
class Line(Trajectory):
    """``q = start + v t``.

    Parameters
    ----------
    start : (float, float)
        Position at ``t = 0`` [m].
    velocity : (float, float)
        Constant velocity ``v`` [m/s], ``|v| > 0``.
    """

    start: Vector
    velocity: Vector

    def __post_init__(self) -> None:
        object.__setattr__(self, 'start', _pair('Line start', self.start))
        object.__setattr__(self, 'velocity', _pair('Line velocity', self.velocity))
        _check_speed_range(self, 'velocity must be nonzero')

    def derivatives(self, t: float) -> tuple[Vector, Vector, Vector, Vector]:
        vx, vy = self.velocity
        return ((self.start[0] + vx * t, self.start[1] + vy * t),
                (vx, vy),
                (0.0, 0.0),
                (0.0, 0.0))

    @property
    def max_speed(self) -> float:
        return math.hypot(*self.velocity)

    @property
    def min_speed(self) -> float:
        return math.hypot(*self.velocity)


@dataclass(frozen=True)
class Sine(Trajectory):
    """``q = [x0 + vx t, y0 + A sin(omega t)]``.

    Parameters
    ----------
    start : (float, float)
        ``(x0, y0)`` [m].
    vx : float
        Forward speed [m/s], nonzero (else the speed reaches 0 at the crests).
    amplitude : float
        ``A`` [m]; its sign only shifts the phase.
    omega : float
        Angular frequency [rad/s].
    """

    start: Vector
    vx: float
    amplitude: float
    omega: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'start', _pair('Sine start', self.start))
        object.__setattr__(self, 'vx', _real('Sine vx', self.vx))
        object.__setattr__(self, 'amplitude', _real('Sine amplitude', self.amplitude))
        object.__setattr__(self, 'omega', _real('Sine omega', self.omega))
        # Multiplied out, not `** 3`: float pow raises OverflowError instead of giving inf.
        _check_speed_range(self, 'vx must be nonzero',
                           self.amplitude * self.omega * self.omega * self.omega)

    def derivatives(self, t: float) -> tuple[Vector, Vector, Vector, Vector]:
        w = self.omega
        c = math.cos(w * t)
        s = math.sin(w * t)
        aw = self.amplitude * w
        aw2 = aw * w
        aw3 = aw2 * w
        return ((self.start[0] + self.vx * t, self.start[1] + self.amplitude * s),
                (self.vx, aw * c),
                (0.0, -aw2 * s),
                (0.0, -aw3 * c))

    @property
    def max_speed(self) -> float:
        return math.hypot(self.vx, self.amplitude * self.omega)

    @property
    def min_speed(self) -> float:
        return abs(self.vx)


@dataclass(frozen=True)
class FigureEight(Trajectory):
    """``q = c + [a sin wt, a sin wt cos wt]`` with ``w = 2 pi / T``.

    Parameters
    ----------
    center : (float, float)
        Centre (the crossing point) ``c`` [m].
    size : float
        ``a > 0`` [m]: the figure spans ``2a`` by ``a``.
    period : float
        ``T > 0`` [s] for one full figure.

    Notes
    -----
    ``|q_dot|^2 = a^2 w^2 (cos^2 wt + cos^2 2wt)``; as a quadratic in
    ``cos^2 wt`` on [0, 1] it ranges over [7/16, 2], so the speed lies in
    ``[a w sqrt(7) / 4, a w sqrt(2)]``.
    """

    center: Vector
    size: float
    period: float
    _omega: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'center', _pair('FigureEight center', self.center))
        object.__setattr__(self, 'size', _positive('FigureEight size', self.size))
        object.__setattr__(self, 'period', _positive('FigureEight period', self.period))
        object.__setattr__(self, '_omega', 2.0 * math.pi / self.period)
        w = self._omega
        _check_speed_range(self, 'size too small for the period', 4.0 * self.size * w * w * w)

    def derivatives(self, t: float) -> tuple[Vector, Vector, Vector, Vector]:
        a = self.size
        w = self._omega
        # sin wt cos wt = sin(2wt) / 2: the double angle keeps the y terms exact.
        c1 = math.cos(w * t)
        s1 = math.sin(w * t)
        c2 = math.cos(2.0 * w * t)
        s2 = math.sin(2.0 * w * t)
        aw = a * w
        aw2 = aw * w
        aw3 = aw2 * w
        return ((self.center[0] + a * s1, self.center[1] + 0.5 * a * s2),
                (aw * c1, aw * c2),
                (-aw2 * s1, -2.0 * aw2 * s2),
                (-aw3 * c1, -4.0 * aw3 * c2))

    @property
    def max_speed(self) -> float:
        return self.size * self._omega * math.sqrt(2.0)

    @property
    def min_speed(self) -> float:
        return self.size * self._omega * math.sqrt(7.0) / 4.0


# type -> (class, config key per constructor argument, in constructor order)
_CONFIG_SCHEMA: dict[str, tuple[type, tuple[tuple[str, Callable[[str, Any], Any]], ...]]] = {
    'circle': (Circle, (('center_m', _pair), ('radius_m', _positive), ('speed_mps', _real))),
    'line': (Line, (('start_m', _pair), ('velocity_mps', _pair))),
    'sine': (Sine, (('start_m', _pair), ('vx_mps', _real), ('amplitude_m', _real),
                    ('omega_radps', _real))),
    'figure_eight': (FigureEight, (('center_m', _pair), ('size_m', _positive),
                                   ('period_s', _positive))),
}


def from_config(config: Mapping) -> Trajectory:
    """Build a trajectory from a scenario's ``reference:`` mapping.

    Parameters
    ----------
    config : Mapping
        ``type`` plus that type's keys::

            type: circle        center_m: [x, y], radius_m, speed_mps
            type: line          start_m: [x, y], velocity_mps: [vx, vy]
            type: sine          start_m: [x, y], vx_mps, amplitude_m, omega_radps
            type: figure_eight  center_m: [x, y], size_m, period_s

    Returns
    -------
    Trajectory

    Raises
    ------
    TrajectoryError
        On an unknown or missing key, a value of the wrong type (a bool is not a
        number, a list must have two elements), a non-finite number, or
        parameters the constructor refuses; the message names the key.
    """
    if not isinstance(config, Mapping):
        raise TrajectoryError(f'reference must be a mapping, got {config!r}')
    if 'type' not in config:
        raise TrajectoryError(f"reference: missing key 'type' (one of {sorted(_CONFIG_SCHEMA)})")
    kind = config['type']
    if not isinstance(kind, str) or kind not in _CONFIG_SCHEMA:
        raise TrajectoryError(
            f"reference: unknown type {kind!r}; 'type' must be one of {sorted(_CONFIG_SCHEMA)}")
    cls, schema = _CONFIG_SCHEMA[kind]
    keys = [key for key, _ in schema]
    unknown = sorted(str(key) for key in config if key != 'type' and key not in keys)
    if unknown:
        raise TrajectoryError(
            f'reference (type {kind}): unknown key(s) {unknown}; expected {keys}')
    missing = [key for key in keys if key not in config]
    if missing:
        raise TrajectoryError(f'reference (type {kind}): missing key(s) {missing}')
    args = [convert(f'reference.{key}', config[key]) for key, convert in schema]
    try:
        return cls(*args)
    except TrajectoryError as exc:
        raise TrajectoryError(f'reference (type {kind}): {exc}') from exc


#: The keys of each trajectory type's configuration besides ``type``.
CONFIG_KEYS = {kind: tuple(key for key, _ in schema) for kind, (_, schema) in _CONFIG_SCHEMA.items()}
