"""Neighbour prediction: what a neighbour's broadcast says about the instant of use.

A neighbour's state and terms hold for the instant ``t_j`` they were stamped with;
where they are used at a later ``t`` (realtime, where a broadcast is 20-100 ms old
when used; a delayed or lossy radio in lockstep and in the centralized simulation;
a neighbour remembered by :mod:`formation_controller.neighbours`), the law mixes the
robot's own state of ``t`` with the neighbour's of ``t_j``, and that inconsistency
is what made the single-rate law diverge with 80 ms-old neighbours (section 7 of
``design/control_law.md``). Prediction advances them to ``t`` instead.

What it assumes
---------------
- The neighbour kept its own ``v`` and ``w`` over ``[t_j, t]``: its state is moved
  along the exact arc of that motion (:func:`advance_state`). The error is of the
  order of ``|v_dot| (t - t_j)^2 / 2`` in position and ``|w_dot| (t - t_j)^2 / 2``
  in heading; a gap of 0.1 s and accelerations of 1 m/s^2 give 5 mm.
- Of the broadcast terms, those with a broadcast rate are advanced to first order:
  ``Omega_j`` by ``Omega_dot_j``, ``alpha_v_j`` by ``alpha_v_dot_j``; ``alpha_phi_j``
  and ``phi_e_j A_Omega_j`` are held (no rate is broadcast for them).
- ``t`` and ``t_j`` are on one clock. In lockstep and in the centralized simulation
  both are period instants, exact. In realtime both are trial times: ROS time since
  the trial's start instant (:mod:`formation_common.trial_time`), a robot's odometry
  read through where its clock stands against the reader's
  (:class:`formation_common.trial_time.ClockOffset`, good to the least transport
  latency, well under a millisecond on one host). An error ``e`` there moves the
  neighbour by ``v e`` (0.5 mm for 1 ms at 0.5 m/s). The hosts of the controllers
  and of the relay must agree on the time, as those of one host do and NTP keeps
  those of several to about a millisecond.

- Not beyond :data:`HORIZON_S`: the memory may hold a silent neighbour for seconds
  (``neighbour_hold_s``), and an arc extrapolated that far drifts from where the
  neighbour is. Information older than the horizon is advanced by the horizon and
  held.

Fresh information (``t == t_j``) is returned as it is, the very object: with
prediction on, a lockstep trial without radio delay or loss is unchanged bit for
bit.
"""

import math

from formation_controller.heading import sinc_terms
from formation_controller.law import RobotState, SharedTerms

#: The longest gap [s] prediction bridges: well beyond the ages a realtime trial sees
#: (20-100 ms from the relay, p99 about 160 ms under load here) and the delays where
#: it helps in the centralized simulation (./scripts/bench margin).
HORIZON_S = 0.5


def advance_state(state, dt):
    """``state`` (a :class:`~formation_controller.law.RobotState`) moved ``dt`` [s]
    along its own ``v, w``: the exact arc of a unicycle.

    ``dphi = w dt``, ``ds = v dt sinc(dphi / 2)``, the position moves by ``ds`` along
    the chord's direction ``phi + dphi / 2``. ``dt == 0`` returns ``state`` itself.
    """
    if dt == 0.0:
        return state
    dphi = state.w * dt
    ds = state.v * dt * sinc_terms(0.5 * dphi)[0]
    mid = state.phi + 0.5 * dphi
    return RobotState(state.x + ds * math.cos(mid), state.y + ds * math.sin(mid),
                      state.phi + dphi, state.v, state.w)


def advance_terms(terms, dt):
    """``terms`` (:class:`~formation_controller.law.SharedTerms`) advanced ``dt`` [s]
    by the rates they carry: ``Omega`` by ``Omega_dot``, ``alpha_v`` by
    ``alpha_v_dot``; the others held. ``dt == 0`` returns ``terms`` itself."""
    if dt == 0.0:
        return terms
    (ox, oy), (odx, ody) = terms.omega, terms.omega_dot
    return SharedTerms(terms.id, (ox + odx * dt, oy + ody * dt), terms.omega_dot,
                       terms.alpha_phi, terms.alpha_v + terms.alpha_v_dot * dt,
                       terms.alpha_v_dot, terms.phi_e_a_omega)
