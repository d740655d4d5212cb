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

The arithmetic is in two kernels (:mod:`formation_loops.kernel`) on tuples, which the
fast study engine calls compiled: :func:`advanced_state` on a state ``(x, y, phi, v,
w)`` (the fields of :class:`~formation_common.values.RobotState`) and
:func:`advanced_terms` on a row of :data:`~formation_controller.law_terms.SHARED_FIELDS`;
:func:`advance_state` and :func:`advance_terms` wrap them for the value objects.
"""

import math

from formation_loops.kernel import kernel
from formation_controller.heading import sinc_terms
from formation_controller.law import RobotState, shared_terms, shared_tuple

#: The longest gap [s] prediction bridges: well beyond the ages a realtime trial sees
#: (20-100 ms from the relay, p99 about 160 ms under load here) and the delays where
#: it helps in the centralized simulation (./scripts/bench margin).
HORIZON_S = 0.5


@kernel
def advanced_state(state, dt):
    """``state = (x, y, phi, v, w)`` [m, m, rad, m/s, rad/s] moved ``dt`` [s] along its
    own ``v, w``: the exact arc of a unicycle; the same 5-tuple layout back.

    ``dphi = w dt``, ``ds = v dt sinc(dphi / 2)``, the position moves by ``ds`` along
    the chord's direction ``phi + dphi / 2``. ``dt == 0`` returns ``state`` itself.
    """
    if dt == 0.0:
        return state
    x, y, phi, v, w = state
    dphi = w * dt
    ds = v * dt * sinc_terms(0.5 * dphi)[0]
    mid = phi + 0.5 * dphi
    return (x + ds * math.cos(mid), y + ds * math.sin(mid), phi + dphi, v, w)


@kernel
def advanced_terms(terms, dt):
    """A row of :data:`~formation_controller.law_terms.SHARED_FIELDS`, ``(omega_x, omega_y,
    omega_dot_x, omega_dot_y, alpha_phi, alpha_v, alpha_v_dot, phi_e_a_omega_x,
    phi_e_a_omega_y)``, advanced ``dt`` [s] by the rates it carries: ``Omega`` by
    ``Omega_dot``, ``alpha_v`` by ``alpha_v_dot``; the others held. The same layout
    back; ``dt == 0`` returns ``terms`` itself."""
    if dt == 0.0:
        return terms
    return (terms[0] + terms[2] * dt, terms[1] + terms[3] * dt, terms[2], terms[3], terms[4],
            terms[5] + terms[6] * dt, terms[6], terms[7], terms[8])


def advance_state(state, dt):
    """``state`` (a :class:`~formation_controller.law.RobotState`) moved ``dt`` [s]
    along its own ``v, w`` (:func:`advanced_state`). ``dt == 0`` returns ``state``
    itself."""
    if dt == 0.0:
        return state
    return RobotState(*advanced_state((state.x, state.y, state.phi, state.v, state.w), dt))


def advance_terms(terms, dt):
    """``terms`` (:class:`~formation_controller.law.SharedTerms`) advanced ``dt`` [s]
    by the rates they carry (:func:`advanced_terms`). ``dt == 0`` returns ``terms``
    itself."""
    if dt == 0.0:
        return terms
    return shared_terms(terms.id, advanced_terms(shared_tuple(terms), dt))
