"""The torque law (38) and the update law of Theta_hat, on their own.

They need only the robot's own ``v, w, phi`` and the kinematic command of the law
(``alpha_v, alpha_w``, their time derivatives, ``kappa`` and ``phi_e``), so they are
the part of the law that can run beside the robot, faster than the network
(section 7 of ``design/control_law.md``). The single-rate law
(:func:`formation_controller.law.control`) and the robot-side loop
(:class:`formation_loops.torque_loop.FormationTorqueLoop`) both call
:func:`torque_law`: the arithmetic exists once, in the kernel :func:`law_torques`
(:mod:`formation_loops.kernel`; so is :func:`stopping_torques`), which the fast
study engine calls too, and with the same inputs all give the same bits.
"""

import math
from dataclasses import dataclass

from formation_loops.kernel import kernel


@dataclass(frozen=True)
class KinematicCommand:
    """What the network-rate part of the law hands the torque law at one instant.

    Attributes
    ----------
    alpha_v, alpha_w : float
        The virtual controls of (28) and (33) [m/s, rad/s].
    alpha_v_dot, alpha_w_dot : float
        Their exact time derivatives along the actual motion.
    kappa : tuple of float
        ``kappa_i`` of (38), the coupling of the formation error into the torque.
    phi_e : float
        The heading error ``phi_i - alpha_phi_i`` [rad].
    """

    alpha_v: float
    alpha_w: float
    alpha_v_dot: float
    alpha_w_dot: float
    kappa: tuple
    phi_e: float


@dataclass(frozen=True)
class TorqueOutput:
    """The torque law's result at one instant.

    Attributes
    ----------
    tau_right, tau_left : float
        Wheel torques [N m]; the right wheel is wheel 1, speed ``(v + b w) / r``.
    theta_hat_dot : tuple of float
        ``Gamma Phi^T varpi_e`` (38).
    varpi_e : tuple of float
        ``(v - alpha_v, w - alpha_w)``.
    """

    tau_right: float
    tau_left: float
    theta_hat_dot: tuple
    varpi_e: tuple


def torque_law(v, w, phi, command, l_diag, gamma_diag, wheel_radius, half_axle, theta_hat):
    """Wheel torques (38) and ``Theta_hat_dot`` from the robot's own state.

    Parameters
    ----------
    v, w, phi : float
        The robot's forward speed [m/s], yaw rate [rad/s] and heading [rad].
    command : KinematicCommand
        The virtual controls and terms to track at this instant.
    l_diag : tuple of float
        Diagonal of ``L_i``.
    gamma_diag : tuple of float
        Diagonal of ``Gamma_i`` (6 entries).
    wheel_radius, half_axle : float
        ``r`` and ``b`` [m].
    theta_hat : sequence of float
        The estimate Theta_hat used (6 entries).

    Returns
    -------
    TorqueOutput
    """
    tau_right, tau_left, theta_hat_dot, varpi_e = law_torques(
        v, w, phi, (command.alpha_v, command.alpha_w, command.alpha_v_dot,
                    command.alpha_w_dot, *command.kappa, command.phi_e),
        l_diag, gamma_diag, wheel_radius, half_axle, theta_hat)
    return TorqueOutput(tau_right=tau_right, tau_left=tau_left,
                        theta_hat_dot=theta_hat_dot, varpi_e=varpi_e)


@kernel
def law_torques(v, w, phi, command, l_diag, gamma_diag, wheel_radius, half_axle, theta_hat):
    """Kernel of :func:`torque_law`: ``(tau_right, tau_left, theta_hat_dot, varpi_e)``
    as in :class:`TorqueOutput` (a 6-tuple and a 2-tuple), with ``command`` the tuple
    ``(alpha_v, alpha_w, alpha_v_dot, alpha_w_dot, kappa_x, kappa_y, phi_e)``
    (:attr:`formation_loops.torque_loop.FormationTorqueLoop.COMMAND_FIELDS`) and the
    other arguments as :func:`torque_law`'s.
    """
    av, aw, avd, awd = command[0], command[1], command[2], command[3]
    k_x, k_y = command[4], command[5]
    ve = v - av
    we = w - aw
    th = theta_hat
    # Phi Theta_hat with Phi of (36)
    f1 = w * w * th[0] - av * th[1] - avd * th[2]
    f2 = -w * v * th[3] - aw * th[4] - awd * th[5]
    l1, l2 = l_diag[0], l_diag[1]
    u1 = -l1 * ve - f1 - (k_x * math.cos(phi) + k_y * math.sin(phi))
    u2 = -l2 * we - f2 - command[6]
    gm = gamma_diag
    theta_hat_dot = (gm[0] * w * w * ve, -gm[1] * av * ve, -gm[2] * avd * ve,
                     -gm[3] * w * v * we, -gm[4] * aw * we, -gm[5] * awd * we)
    return ((u1 + half_axle * u2) / wheel_radius, (u1 - half_axle * u2) / wheel_radius,
            theta_hat_dot, (ve, we))


@kernel
def stopping_torques(v, w, l_diag, wheel_radius, half_axle):
    """Kernel: the wheel torques ``(tau_right, tau_left)`` that drive ``v`` and ``w``
    to zero, ``B (-L varpi)``, with ``l_diag`` the diagonal of ``L`` (2 entries).

    The velocity loop of (38) with zero virtual controls and no model terms, which
    a controller that cannot run the law has no reason to trust. It provably
    brakes: with ``omega = B varpi`` the wheels' kinetic energy
    ``omega^T M omega / 2`` has the rate ``-omega^T (D + B L B^-1) omega`` (the
    Coriolis matrix ``C`` is skew), and ``B L B^-1 = [[l1 + l2, l1 - l2],
    [l1 - l2, l1 + l2]] / 2`` is positive definite for ``l1, l2 > 0``. Compensating
    the damping instead would only take away some of that rate.
    """
    u1 = -l_diag[0] * v
    u2 = -l_diag[1] * w
    return (u1 + half_axle * u2) / wheel_radius, (u1 - half_axle * u2) / wheel_radius
