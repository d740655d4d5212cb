"""True wheel-level dynamics of one differential-drive robot, eq. (1)-(3) of the paper.

This is the plant, not the controller's model: it integrates the wheel speeds under
``M omega_dot = -C(phi_dot) omega - D omega + tau`` with the full damping matrix ``D``,
so a robot with ``d11 != d22`` is a real mismatch for the adaptive law (design note,
sections 1 and 2). It imports nothing from ROS, so the simulator node only steps it
and the physics can be tested and reused on its own.

The step uses scalar ``math`` only: it runs many times per control period per robot,
and plain IEEE double arithmetic gives the same bits in every process that calls it.
Its arithmetic and rules are kernels (:mod:`formation_loops.kernel`, from
:func:`body_speeds` on) that :class:`RobotPhysics` calls, and so does the fast engine.
"""

import math
from dataclasses import dataclass

from formation_loops.kernel import kernel
from formation_loops.robot_loop import LoopState

#: Status codes of :func:`state_status` and :func:`loop_substep`.
STEP_OK, TAU_RIGHT_NOT_FINITE, TAU_LEFT_NOT_FINITE, STATE_NOT_FINITE = 0, 1, 2, 3

_POSITIVE_FIELDS = ('r', 'b', 'mc', 'mw')
_NON_NEGATIVE_FIELDS = ('a', 'Ic', 'Iw', 'Im', 'd11', 'd22')


class PhysicsError(ValueError):
    """Invalid physical parameters or step arguments.

    Also raised by :meth:`RobotPhysics.step` when an integration step would leave the
    state non-finite, so a diverging simulation stops instead of carrying NaN.
    """


def _real(name, value):
    """Return ``value`` as a float (possibly inf or NaN), or raise PhysicsError naming ``name``."""
    # float() would also accept True and '0.3'; neither is a measured quantity.
    if isinstance(value, (bool, str, bytes)):
        raise PhysicsError(f'{name} must be a real number, got {value!r}')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise PhysicsError(f'{name} must be a real number, got {value!r}') from None
    return number


def _finite(name, value):
    """Return ``value`` as a finite float, or raise PhysicsError naming ``name``."""
    number = _real(name, value)
    if not math.isfinite(number):
        raise PhysicsError(f'{name} must be finite, got {value!r}')
    return number


def _substep_length(dt, substeps):
    """``(dt, dt / substeps)`` of a step, after checking both (PhysicsError)."""
    dt = _finite('dt', dt)
    if not dt > 0.0:
        raise PhysicsError(f'dt must be > 0, got {dt!r}')
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise PhysicsError(f'substeps must be an integer >= 1, got {substeps!r}')
    return dt, dt / substeps


@dataclass(frozen=True)
class PhysicalParams:
    """Physical parameters of one robot (design note, section 1).

    Parameters
    ----------
    r, b : float
        Wheel radius and HALF the distance between the wheels [m], > 0.
    a : float
        Distance from the axle midpoint P0 to the centre of mass [m], >= 0.
    mc, mw : float
        Mass of the body without wheels and motors, and of one wheel with its
        motor [kg], > 0.
    Ic : float
        Moment of inertia of the body about the vertical axis through the centre
        of mass [kg m^2], >= 0.
    Iw, Im : float
        Moments of inertia of one wheel with its motor about the wheel axis and
        about a wheel diameter [kg m^2], >= 0.
    d11, d22 : float
        Damping of the right and the left wheel [N m s], >= 0.

    Raises
    ------
    PhysicsError
        If a field is not a finite real number, violates its sign constraint, or
        the parameters give a derived quantity that is not finite or an ``Mbar``
        that is not positive definite. The message names the field.
    """

    r: float
    b: float
    a: float
    mc: float
    mw: float
    Ic: float
    Iw: float
    Im: float
    d11: float
    d22: float

    def __post_init__(self):
        for name in _POSITIVE_FIELDS + _NON_NEGATIVE_FIELDS:
            value = _finite(name, getattr(self, name))
            if name in _POSITIVE_FIELDS and not value > 0.0:
                raise PhysicsError(f'{name} must be > 0, got {value!r}')
            if name in _NON_NEGATIVE_FIELDS and not value >= 0.0:
                raise PhysicsError(f'{name} must be >= 0, got {value!r}')
            # Normalised to float so every later expression is plain double arithmetic.
            object.__setattr__(self, name, value)
        (_, dbar_12), (dbar_21, _) = self.dbar()
        derived = (('m', self.m), ('I', self.I), ('c', self.c), ('m11', self.m11),
                   ('m12', self.m12), ('c / b', self.c / self.b), ('Dbar_12', dbar_12),
                   ('Dbar_21', dbar_21))
        for name, value in derived:
            if not math.isfinite(value):
                raise PhysicsError(f'derived {name} is not finite: parameters too extreme')
        # In exact arithmetic the sign constraints above already make Mbar positive
        # definite; in floating point an extreme r or b can underflow or overflow it,
        # and the step divides by both diagonal entries.
        mbar_v, mbar_w = self.mbar()
        if not (mbar_v > 0.0 and math.isfinite(mbar_v)):
            raise PhysicsError(
                f'Mbar is not positive definite: m11 + m12 = {mbar_v!r} (from r, mc, mw, Iw)')
        if not (mbar_w > 0.0 and math.isfinite(mbar_w)):
            raise PhysicsError(
                f'Mbar is not positive definite: m11 - m12 = {mbar_w!r} '
                '(from r, b, a, mc, mw, Ic, Im, Iw)')

    @property
    def m(self) -> float:
        """Total mass ``mc + 2 mw`` [kg]."""
        return self.mc + 2.0 * self.mw

    @property
    def I(self) -> float:  # noqa: E743  (the paper's symbol)
        """Total moment of inertia about P0, ``mc a^2 + 2 mw b^2 + Ic + 2 Im`` [kg m^2]."""
        return (self.mc * self.a * self.a + 2.0 * self.mw * self.b * self.b
                + self.Ic + 2.0 * self.Im)

    @property
    def c(self) -> float:
        """Coriolis coefficient ``r^2 mc a / (2 b)``."""
        return self.r * self.r * self.mc * self.a / (2.0 * self.b)

    @property
    def m11(self) -> float:
        """Diagonal of M, ``r^2 (m b^2 + I) / (4 b^2) + Iw``."""
        return 0.25 * self.r * self.r * (self.m + self._inertia_per_b2()) + self.Iw

    @property
    def m12(self) -> float:
        """Off-diagonal of M, ``r^2 (m b^2 - I) / (4 b^2)``."""
        return 0.25 * self.r * self.r * (self.m - self._inertia_per_b2())

    def _inertia_per_b2(self):
        # I / b^2 as (I / b) / b: b * b can underflow to zero where b itself does not.
        return self.I / self.b / self.b

    def mbar(self) -> tuple[float, float]:
        """Diagonal of ``Mbar = B^-1 M B``: ``(m11 + m12, m11 - m12)``, the entries for
        ``v`` and for ``w``."""
        return (self.m11 + self.m12, self.m11 - self.m12)

    def dbar(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Full ``Dbar = B^-1 D B`` with ``B = (1/r) [[1, b], [1, -b]]``, as the rows of
        the 2x2 matrix. Its diagonal is ``(d11 + d22) / 2``; the off-diagonals
        ``b (d11 - d22) / 2`` and ``(d11 - d22) / (2 b)`` vanish only when ``d11 == d22``.
        """
        # Halved before adding so that d11 + d22 cannot overflow (halving a normal float is exact).
        mean = 0.5 * self.d11 + 0.5 * self.d22
        half_gap = 0.5 * self.d11 - 0.5 * self.d22
        return ((mean, self.b * half_gap), (half_gap / self.b, mean))

    def true_theta(self) -> tuple[float, ...]:
        """Theta of eq. (36) as the controller's model sees it: ``(b c, Dbar_11,
        m11 + m12, c / b, Dbar_22, m11 - m12)`` with ``Dbar = B^-1 D B``. The model (36)
        has no place for the off-diagonals of ``Dbar``, so when ``d11 != d22`` this is
        the best the estimate can reach, not an exact fit."""
        (dbar_11, _), (_, dbar_22) = self.dbar()
        mbar_v, mbar_w = self.mbar()
        return (self.b * self.c, dbar_11, mbar_v, self.c / self.b, dbar_22, mbar_w)

    def plant_constants(self) -> tuple[float, ...]:
        """What the step's kernels know of the robot: ``(half_r, yaw_gain, c, d11, d22,
        mbar_v, mbar_w)``, i.e. ``r / 2``, ``r / (2 b)``, :attr:`c`, the dampings and
        :meth:`mbar`."""
        mbar_v, mbar_w = self.mbar()
        return (0.5 * self.r, self.r / (2.0 * self.b), self.c, self.d11, self.d22,
                mbar_v, mbar_w)


@dataclass
class WheelState:
    """Mutable state of one robot.

    Attributes
    ----------
    x, y : float
        Position of the axle midpoint P0 in the world frame [m].
    phi : float
        Heading [rad], real-valued: integrated and never wrapped, because the
        controller's heading error must stay continuous.
    omega_right, omega_left : float
        Speeds [rad/s] of wheel 1, ``(v + b w) / r`` (the right wheel under REP-103,
        where ``w > 0`` turns left), and of wheel 2, ``(v - b w) / r``.
    """

    x: float
    y: float
    phi: float
    omega_right: float
    omega_left: float


class RobotPhysics:
    """One robot's wheel-level dynamics, stepped with held wheel torques (:meth:`step`)
    or with a loop beside the motors consulted every substep (:meth:`step_with_loop`).

    The integrated state is ``[x, y, phi, omega_right, omega_left]`` under::

        eta_dot = J(phi) omega,  J = (r/2) [[cos phi, cos phi], [sin phi, sin phi], [1/b, -1/b]]
        M omega_dot = -C(phi_dot) omega - D omega + tau

    Parameters
    ----------
    params : PhysicalParams
        The robot's true parameters.
    x, y, phi : float
        Initial pose [m, m, rad]; ``phi`` is kept as given (not wrapped).
    v, w : float, optional
        Initial forward speed [m/s] and yaw rate [rad/s], converted to wheel speeds.
    torque_limit : float or None, optional
        Actuator limit [N m]: each commanded wheel torque is clipped to
        ``[-torque_limit, torque_limit]``. ``None`` (and ``math.inf``) means no limit.

    Attributes
    ----------
    state : WheelState
        Current state; :meth:`step` replaces its fields in place.
    torque_limit_hits : int
        Number of (step, wheel) pairs whose commanded torque was clipped.

    Raises
    ------
    PhysicsError
        If ``params`` is not a PhysicalParams, an initial value is not finite, or
        ``torque_limit`` is not ``None`` or a positive number.
    """

    def __init__(self, params: PhysicalParams, x: float, y: float, phi: float,
                 v: float = 0.0, w: float = 0.0, torque_limit: float | None = None):
        if not isinstance(params, PhysicalParams):
            raise PhysicsError(f'params must be a PhysicalParams, got {type(params).__name__}')
        x, y, phi, v, w = (_finite(name, value) for name, value in
                           (('x', x), ('y', y), ('phi', phi), ('v', v), ('w', w)))
        if torque_limit is not None:
            torque_limit = _real('torque_limit', torque_limit)
            if not torque_limit > 0.0:
                raise PhysicsError(f'torque_limit must be > 0 or None, got {torque_limit!r}')
        self._params = params
        self._torque_limit = torque_limit
        self.state = WheelState(x, y, phi, (v + params.b * w) / params.r,
                                (v - params.b * w) / params.r)
        self.torque_limit_hits = 0
        #: The wheels' angles [rad] (right, left), from 0 at the start: for
        #: joint_states only, so robot_state_publisher turns the wheels; integrated
        #: by the trapezoid rule over each step (nothing reads them back).
        self.wheel_angles = (0.0, 0.0)
        # Cached because the derived values are properties and the step is hot;
        # params is frozen and read-only here, so the cache cannot go stale.
        self._constants = params.plant_constants()
        self._limit = math.inf if torque_limit is None else torque_limit

    @property
    def params(self) -> PhysicalParams:
        """The robot's true physical parameters (read-only)."""
        return self._params

    @property
    def torque_limit(self) -> float | None:
        """Wheel torque limit [N m], or ``None`` for none (read-only)."""
        return self._torque_limit

    @property
    def v(self) -> float:
        """Forward speed of P0, ``r (omega_right + omega_left) / 2`` [m/s]."""
        return body_speeds(self._constants, self.state.omega_right, self.state.omega_left)[0]

    @property
    def w(self) -> float:
        """Yaw rate, ``r (omega_right - omega_left) / (2 b)`` [rad/s], > 0 turning left."""
        return body_speeds(self._constants, self.state.omega_right, self.state.omega_left)[1]

    def loop_state(self):
        """The current state as a loop beside the motors measures it
        (:class:`formation_loops.robot_loop.LoopState`)."""
        s = self.state
        return LoopState(s.x, s.y, s.phi,
                         *body_speeds(self._constants, s.omega_right, s.omega_left),
                         s.omega_right, s.omega_left)

    def step(self, tau_right: float, tau_left: float, dt: float, substeps: int) -> None:
        """Advance by ``dt`` with the wheel torques held constant.

        This is the zero-order hold of one control period, integrated with
        ``substeps`` classic RK4 steps of ``dt / substeps`` (:func:`rk4_substep`).

        Parameters
        ----------
        tau_right, tau_left : float
            Commanded torques of wheel 1 (right) and wheel 2 (left) [N m]; clipped
            to ``+-torque_limit`` first (:func:`clip_torques`), each clipped wheel
            adding one to :attr:`torque_limit_hits`.
        dt, substeps : float, int
            Duration [s], finite and > 0, and number of RK4 steps, >= 1.

        Raises
        ------
        PhysicsError
            If a torque or ``dt`` is not finite, ``dt <= 0``, ``substeps`` is not an
            integer >= 1, or the integration would make the state non-finite. The
            state and the hit count are then left as they were.
        """
        tau1, tau2 = _finite('tau_right', tau_right), _finite('tau_left', tau_left)
        dt, h = _substep_length(dt, substeps)
        tau1, tau2, hits = clip_torques(self._limit, tau1, tau2)
        s = self.state
        state = (s.x, s.y, s.phi, s.omega_right, s.omega_left)
        for _ in range(substeps):
            state = rk4_substep(self._constants, state, tau1, tau2, h)
        self._commit(state, dt, tau1, tau2)
        self.torque_limit_hits += hits

    def step_with_loop(self, torques, t, dt, substeps):
        """Advance by ``dt`` with a loop beside the motors consulted every substep.

        The torque loop of section 7 of the design note: before each of the
        ``substeps`` RK4 steps of ``h = dt / substeps`` (the substep that starts at
        ``t + s h``), ``torques`` is asked for the wheel torques from the robot's
        current state, and they are held over that substep (:func:`loop_substep`).

        Parameters
        ----------
        torques : callable
            ``torques(t_s, state) -> (tau_right, tau_left)`` [N m], with ``state`` a
            :class:`formation_loops.robot_loop.LoopState`, for instance
            :meth:`formation_loops.robot_loop.RobotLoop.torques`. The torques are
            clipped to ``+-torque_limit`` as in :meth:`step`, each clipped wheel of
            each substep adding one to :attr:`torque_limit_hits`.
        t, dt : float
            Trial time [s] at the start of the step, and its duration [s], > 0.
        substeps : int
            Number of RK4 steps (and of loop steps), >= 1.

        Returns
        -------
        tuple of float
            ``(tau_right, tau_left)`` of the first substep, as commanded (before any
            limit): the torque that holds for ``t``.

        Raises
        ------
        PhysicsError
            As :meth:`step`, or if the loop returns a non-finite torque; the state
            and the hit count are then left as they were (the loop's own state is
            the loop's).
        """
        t = _finite('t', t)
        dt, h = _substep_length(dt, substeps)
        s = self.state
        state = (s.x, s.y, s.phi, s.omega_right, s.omega_left)
        constants = self._constants
        hits = 0
        first = None
        for n in range(substeps):
            x, y, phi, w1, w2 = state
            tau_right, tau_left = torques(
                t + n * h, LoopState(x, y, phi, *body_speeds(constants, w1, w2), w1, w2))
            tau1, tau2 = _real('tau_right', tau_right), _real('tau_left', tau_left)
            status, state, clipped = loop_substep(constants, self._limit, state, tau1, tau2, h)
            if status in (TAU_RIGHT_NOT_FINITE, TAU_LEFT_NOT_FINITE):
                name, value = ((('tau_right', tau_right), ('tau_left', tau_left))
                               [status - TAU_RIGHT_NOT_FINITE])
                raise PhysicsError(f'{name} must be finite, got {value!r}')
            if first is None:
                first = (tau1, tau2)
            hits += clipped
            if status == STATE_NOT_FINITE:
                # Said here, not as the loop's non-finite torque at the next substep.
                raise PhysicsError(
                    f'integration diverged: state became non-finite in substep {n + 1} of '
                    f'{substeps} of the period from t = {t:.4f} s, which started at '
                    f'v = {self.v:.6g} m/s, w = {self.w:.6g} rad/s '
                    f'(first torques {first[0]:.6g}, {first[1]:.6g} N m; state left unchanged)')
        self._commit(state, dt, *first)
        self.torque_limit_hits += hits
        return first

    def _commit(self, state, dt, tau1, tau2):
        if state_status(state) != STEP_OK:
            raise PhysicsError(
                f'integration diverged: state became non-finite over dt = {dt!r} with '
                f'tau_right = {tau1!r}, tau_left = {tau2!r} (state left unchanged)')
        s = self.state
        right, left = self.wheel_angles
        self.wheel_angles = (right + 0.5 * dt * (s.omega_right + state[3]),
                             left + 0.5 * dt * (s.omega_left + state[4]))
        s.x, s.y, s.phi, s.omega_right, s.omega_left = state


@kernel
def body_speeds(constants, w1, w2):
    """Kernel: ``(v, w)`` of the wheel speeds ``w1`` (right), ``w2`` (left);
    ``constants`` of :meth:`PhysicalParams.plant_constants` (so are all below)."""
    return constants[0] * (w1 + w2), constants[1] * (w1 - w2)


@kernel
def plant_rates(constants, phi, w1, w2, tau1, tau2):
    """Kernel: time derivative of ``(x, y, phi, omega_right, omega_left)``."""
    phi_dot = constants[1] * (w1 - w2)
    f1 = tau1 - constants[2] * phi_dot * w2 - constants[3] * w1
    f2 = tau2 + constants[2] * phi_dot * w1 - constants[4] * w2
    # M = [[m11, m12], [m12, m11]] decouples into the sum and the difference of
    # the wheel accelerations, with pivots m11 + m12 and m11 - m12 (Mbar).
    sum_dot = (f1 + f2) / constants[5]
    diff_dot = (f1 - f2) / constants[6]
    speed_sum = constants[0] * (w1 + w2)
    return (speed_sum * math.cos(phi), speed_sum * math.sin(phi), phi_dot,
            0.5 * (sum_dot + diff_dot), 0.5 * (sum_dot - diff_dot))


@kernel
def rk4_substep(constants, state, tau1, tau2, h):
    """Kernel: ``state = (x, y, phi, omega_right, omega_left)`` after one classic RK4
    step of ``h`` [s] under the held torques ``tau1`` (right), ``tau2`` [N m]."""
    x, y, phi, w1, w2 = state[0], state[1], state[2], state[3], state[4]
    half_h = 0.5 * h
    sixth_h = h / 6.0
    # x and y do not feed back into the rates, so only phi and the wheel speeds
    # need the intermediate RK4 stages.
    ax, ay, ap, a1, a2 = plant_rates(constants, phi, w1, w2, tau1, tau2)
    bx, by, bp, b1, b2 = plant_rates(constants, phi + half_h * ap, w1 + half_h * a1,
                                     w2 + half_h * a2, tau1, tau2)
    cx, cy, cp, c1, c2 = plant_rates(constants, phi + half_h * bp, w1 + half_h * b1,
                                     w2 + half_h * b2, tau1, tau2)
    ex, ey, ep, e1, e2 = plant_rates(constants, phi + h * cp, w1 + h * c1, w2 + h * c2,
                                     tau1, tau2)
    return (x + sixth_h * (ax + 2.0 * (bx + cx) + ex),
            y + sixth_h * (ay + 2.0 * (by + cy) + ey),
            phi + sixth_h * (ap + 2.0 * (bp + cp) + ep),
            w1 + sixth_h * (a1 + 2.0 * (b1 + c1) + e1),
            w2 + sixth_h * (a2 + 2.0 * (b2 + c2) + e2))


@kernel
def clip_torques(limit, tau1, tau2):
    """Kernel: ``(tau1, tau2, hits)``, the torques within ``+-limit`` (``math.inf``:
    none) and how many of them were clipped."""
    hits = 0
    if abs(tau1) > limit:
        tau1, hits = math.copysign(limit, tau1), hits + 1
    if abs(tau2) > limit:
        tau2, hits = math.copysign(limit, tau2), hits + 1
    return tau1, tau2, hits


@kernel
def state_status(state):
    """Kernel: :data:`STATE_NOT_FINITE` if an entry of ``state`` is not finite, else 0."""
    for n in range(5):
        if not math.isfinite(state[n]):
            return STATE_NOT_FINITE
    return STEP_OK


@kernel
def loop_substep(constants, limit, state, tau_right, tau_left, h):
    """Kernel: ``(status, state, hits)`` of one substep of :meth:`RobotPhysics.step_with_loop`:
    a non-finite torque's status (right first), ``state`` as given and no hits; else
    :func:`clip_torques`, :func:`rk4_substep` and :func:`state_status` of the result."""
    if not math.isfinite(tau_right):
        return TAU_RIGHT_NOT_FINITE, state, 0
    if not math.isfinite(tau_left):
        return TAU_LEFT_NOT_FINITE, state, 0
    tau1, tau2, hits = clip_torques(limit, tau_right, tau_left)
    after = rk4_substep(constants, state, tau1, tau2, h)
    return state_status(after), after, hits


def substeps_for(period, max_step):
    """RK4 substeps per control ``period`` so that none is longer than ``max_step``."""
    # The slack keeps 0.01 / 0.001 = 10.000000000000002 from becoming 11.
    return max(1, math.ceil(period / max_step - 1e-9))
