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
  both are period instants, exact. In realtime both are trial times on the
  reference generator's clock as each controller reconstructs it
  (:class:`ClockOffset`), so their difference is right to within the least
  transport latency of the messages the clocks are read from (well under a
  millisecond on one host); an error ``e`` there moves the neighbour by ``v e``
  (0.5 mm for 1 ms at 0.5 m/s). Offsets between clocks need not be known (they are
  measured, least latency included); the clocks must run at one rate, as those of
  one host do and NTP keeps those of several (drift over a trial well under a
  millisecond).

- Not beyond :data:`HORIZON_S`: the memory holds a silent neighbour's broadcast for
  seconds (``neighbour_hold_s``), and an arc extrapolated that far can bring a robot
  that has left back within reach (a ghost, then forgotten within ``b_ij``: a
  switch). Information older than the horizon is advanced by the horizon and held.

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


class ClockOffset:
    """Where another node's clock stands against this one, from its stamped messages.

    A message stamped ``t`` [s] by the other clock arrives at this clock's ``arrival``
    [ns] = ``t`` + offset + latency, latency >= 0; the smallest ``arrival - t`` seen is
    the best estimate of the offset (within the least latency, well under a
    millisecond on one host). A message handled late, by a process short of CPU,
    only looks older: it never moves the estimate, unlike "the latest stamp plus the
    time since it arrived". It assumes the two clocks run at the same rate, as the
    system clocks of one host do (hosts apart: synchronised by NTP/PTP).
    """

    def __init__(self):
        self.offset_ns = None

    def hear(self, arrival_ns, stamp_s):
        """A message stamped ``stamp_s`` [s] arrived at ``arrival_ns`` [ns] here."""
        offset_ns = arrival_ns - round(stamp_s * 1e9)
        if self.offset_ns is None or offset_ns < self.offset_ns:
            self.offset_ns = offset_ns

    def remote(self, local_ns):
        """The other clock's time [s] at this clock's ``local_ns`` [ns] (None before
        any message)."""
        return None if self.offset_ns is None else (local_ns - self.offset_ns) * 1e-9

    def local(self, stamp_s):
        """This clock's time [ns] at the other clock's ``stamp_s`` [s] (None before
        any message)."""
        return None if self.offset_ns is None else round(stamp_s * 1e9) + self.offset_ns
