"""The plain values the two sides of a robot and the world exchange: a robot's
planar state, the terms it shares with its neighbours, the common reference.

The message codecs (:mod:`formation_common.codecs`) convert messages to and from
these, the law (:mod:`formation_controller.law`) and the reference
(:mod:`reference_generator.trajectories`) compute on them. Plain dataclasses: no ROS; and the reference as the tuple the
kernels (:mod:`formation_loops.kernel`) take.
"""

from dataclasses import dataclass, fields
from operator import attrgetter


@dataclass(frozen=True)
class RobotState:
    """Planar state of a robot: P0 position [m], heading [rad], v [m/s], w [rad/s]."""

    x: float
    y: float
    phi: float
    v: float
    w: float


@dataclass(frozen=True)
class SharedTerms:
    """What a robot tells its neighbours after phase 1 (besides its state).

    Attributes
    ----------
    id : int
    omega, omega_dot : tuple of float
        ``Omega_i`` (23) and its exact time derivative.
    alpha_phi, alpha_v, alpha_v_dot : float
        The virtual controls of (28) and ``d alpha_v / dt``; sent rather than
        recomputed from ``Omega`` so a neighbour with other gains is still right.
    phi_e_a_omega : tuple of float
        ``phi_e_i * dA/dOmega_i``, the robot's term in its neighbours' ``kappa``.
    """

    id: int
    omega: tuple
    omega_dot: tuple
    alpha_phi: float
    alpha_v: float
    alpha_v_dot: float
    phi_e_a_omega: tuple


@dataclass(frozen=True)
class ReferenceSample:
    """The reference and its derivatives at one instant.

    Attributes
    ----------
    t : float
        Time [s].
    x, y : float
        Position ``q_od`` [m].
    vx, vy : float
        Velocity ``q_od_dot`` [m/s].
    ax, ay : float
        Acceleration ``q_od_ddot`` [m/s^2].
    jx, jy : float
        Jerk ``q_od_dddot`` [m/s^3].
    phi : float
        Heading ``phi_od = atan2(vy, vx)`` in (-pi, pi] [rad].
    phi_dot, phi_ddot : float
        First and second time derivatives of ``phi_od``.
    u : float
        Speed ``u_od = |q_od_dot| > 0`` [m/s].
    u_dot, u_ddot : float
        First and second time derivatives of ``u_od``.
    """

    t: float
    x: float
    y: float
    vx: float
    vy: float
    ax: float
    ay: float
    jx: float
    jy: float
    phi: float
    phi_dot: float
    phi_ddot: float
    u: float
    u_dot: float
    u_ddot: float


#: The fields of :class:`ReferenceSample` but ``t``, in order: the layout of the
#: reference as a tuple, which the kernels take (:func:`reference_tuple`).
REFERENCE_FIELDS = tuple(f.name for f in fields(ReferenceSample) if f.name != 't')

_reference_fields = attrgetter(*REFERENCE_FIELDS)


def reference_tuple(sample):
    """The :class:`ReferenceSample` ``sample`` as a tuple of floats in the order of
    :data:`REFERENCE_FIELDS` (``t`` left out)."""
    return _reference_fields(sample)
