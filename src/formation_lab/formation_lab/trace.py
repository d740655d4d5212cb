"""The record of one trial, at every control period, whoever produced it.

The centralized simulation fills a :class:`Trace` directly; the distributed system
rebuilds one from what its nodes published. Metrics, ``samples.csv`` and the plots
are computed from a Trace only, so every way of running a scenario is compared on
the same ground.
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trace:
    """Per-period arrays of a trial with ``K`` recorded periods and ``N`` robots.

    Row ``k`` holds the state at ``t[k] = k * control_period_s`` and what the
    controllers computed from it (the torque then held over ``[t[k], t[k+1])``).
    Robots are in ascending id order along the ``N`` axis.

    Attributes
    ----------
    robot_ids : tuple of int
        Robot ids, ascending, one per column.
    safety_radius : ndarray, shape (N,)
        R_i [m], for clearances and safety circles.
    t : ndarray, shape (K,)
        Trial time [s].
    x, y, yaw : ndarray, shape (K, N)
        Pose of P0 in the world frame [m, m, rad]; ``yaw`` is the real-valued
        (unwrapped) heading.
    v, w : ndarray, shape (K, N)
        Forward speed [m/s] and yaw rate [rad/s].
    x_ref, y_ref : ndarray, shape (K, N)
        The robot's own reference q_id = q_od + l_i [m].
    heading_ref : ndarray, shape (K,)
        phi_od, heading of the common reference [rad].
    phi_e : ndarray, shape (K, N)
        phi_i - alpha_phi_i, continuous (never wrapped after the start) [rad].
    theta_hat : ndarray, shape (K, N, 6)
        Parameter estimates Theta_hat_i (with the torque loop at the robot, the
        loop's estimate at ``t[k]``).
    theta_true : ndarray, shape (N, 6)
        True Theta of each robot (diagonal of B^-1 D B for the damping entries).
    torque : ndarray, shape (K, N, 2)
        Commanded wheel torques [N m], columns (right, left), before any limit (with
        the torque loop at the robot, the loop's torque at ``t[k]``, which it
        recomputes every substep).
    lyapunov : ndarray, shape (K,)
        phi_II of eq. (37) with the true Theta; NaN where not available.
    lyapunov_applies : bool
        False when some robot has d11 != d22: phi_II is then only indicative.
    torque_limit_hits : ndarray, shape (N,)
        (period, wheel) pairs whose torque the physics clipped.
    diverged : dict or None
        ``{'robot': id, 't_s': t, 'reason': text}`` when the run stopped early, with
        ``'kind'`` (the controller's stop, e.g. ``'safety violation'``) where a
        controller stopped it in the centralized simulation.
    sample_every : int
        Periods per row of ``samples.csv``.
    applied_torque : ndarray, shape (K, N, 2), or None
        The wheel torques the robots applied at the start of each period [N m],
        before any limit: the held command, or the first substep's of a loop beside
        the motors (the torque loop, a velocity-controlled robot's wheel-speed loop);
        0 in the last row. Only the centralized simulation records it.
    """

    robot_ids: tuple
    safety_radius: np.ndarray
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    w: np.ndarray
    x_ref: np.ndarray
    y_ref: np.ndarray
    heading_ref: np.ndarray
    phi_e: np.ndarray
    theta_hat: np.ndarray
    theta_true: np.ndarray
    torque: np.ndarray
    lyapunov: np.ndarray
    lyapunov_applies: bool
    torque_limit_hits: np.ndarray
    sample_every: int
    diverged: dict | None = field(default=None)
    applied_torque: np.ndarray | None = field(default=None)
