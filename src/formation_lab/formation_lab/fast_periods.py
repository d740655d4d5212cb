"""The fast engine's period loop: the centralized simulation on arrays, compiled.

:func:`run_periods` does, period by period, what :func:`formation_lab.simulation.simulate`
does through the per-robot runtimes, in the same order and with the same kernels
(:mod:`formation_loops.kernel`): the link decisions of the range relay, each
robot's neighbour memory, phase 1 for every robot, phase 2 robot by robot with the
stop rules, the robot side's rules, then each plant over the period. What the
runtimes keep in objects is kept here in arrays (:class:`Work`, built by
:mod:`formation_lab.fast_engine`), one row per robot in ascending id order.

What one period passes from stage to stage (the neighbours selected, the phase-1
results) are lists of tuples, as the per-robot runtimes pass them; compiled, a
tuple is read by value, while an array's row is a view, reference-counted at every
access, which cost more than the arithmetic (measured: phase 2 took 1.9 us a robot
on array rows).

Every function here is a kernel: :mod:`formation_lab.fast_engine` compiles
:func:`run_periods` with numba, and the same functions run as plain Python too
(slowly), which is how a disagreement is traced. The robot side and the plants are
:mod:`formation_lab.fast_plant`'s. Each stage takes the whole state once per
period and binds the arrays it uses to local names (each access to a field of a
tuple of arrays is reference-counted too).

The lockstep memory holds broadcasts only (relayed states reach a controller in
realtime); a delayed link delivers what was sent ``delay`` periods before, from a
ring of ``delay + 1`` periods.
"""

import math
from collections import namedtuple

from formation_common.frames import measured_yaw
from formation_loops.kernel import kernel
from formation_controller.law_terms import kinematic_terms, lyapunov_share, phase1_terms
from formation_controller.baselines import baseline_phase1
from formation_controller.neighbours import (
    RECALL_NONE, ahead_s, beyond_b, range_kept, recall_rule)
from formation_controller.prediction import advanced_state, advanced_terms
from formation_controller.runtime import all_finite
from formation_loops.torque_law import law_torques
from formation_loops.torque_loop import command_status
from formation_network.radio import hears_xy, link_lost
from robot_sim_node.physics import body_speeds
from formation_lab.fast_plant import (
    DRIVE_TORQUE_LOOP, END_NOT_FINITE, END_VIOLATION, accept, advance_all, last_loop_torques,
    row5, row6, row9)
from formation_lab.simulation import robot_lyapunov

#: Law kinds (``Setup.law_kind``): the paper's law, or a baseline
#: (``Setup.base_kind``: :data:`formation_controller.baselines.BASELINE_KINDS`).
PAPER_LAW, BASELINE = 0, 1

#: What does not change over a run (arrays: one row per robot, ascending id).
Setup = namedtuple('Setup', [
    'n_rows', 'dt', 'substeps', 'h',
    'ids', 'offset', 'plant', 'torque_limit', 'sanity', 'rb', 'rc', 'drive',
    'pair_a', 'pair_b', 'ref',
    'law_kind', 'base_kind', 'k0', 'k_phi', 'l_diag', 'gamma', 'p', 'q', 'bump_scale', 'base_gains',
    'theta_true', 'mbar', 'inv_gamma', 'lyapunov_on',
    'loop_hold', 'loop_bounds', 'theta0', 'limits', 'pi',
    'delay', 'loss', 'seed', 'hold_s', 'speed_bound', 'predict',
    'max_speed', 'max_yaw_rate', 'timeout'])

#: What a run changes (arrays, one row per robot, ascending id).
Work = namedtuple('Work', [
    'plant_state', 'own', 'hits',
    'phi_e', 'has_phi_e', 'theta',
    'loop_cmd', 'loop_tk', 'loop_theta', 'limiter', 'pi_state', 'wheel_set',
    'held_k', 'has_held', 'held_tau', 'braking',
    'mem_has', 'mem_t', 'mem_state', 'mem_terms',
    'up', 'sent_state', 'sent_terms',
    'command'])

#: The trace's arrays (:class:`formation_lab.trace.Trace`) and the run's end.
Record = namedtuple('Record', [
    'x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref', 'phi_e', 'heading_ref', 'lyapunov',
    'theta_hat', 'torque', 'applied', 'info'])
_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_ZERO9 = (0.0,) * 9
_ZERO11 = (0.0,) * 11
_ZERO44 = (_ZERO4,) * 4


@kernel
def run_periods(setup, work, rec):
    """Run every period; returns ``(rows, end, robot, t_s)``: the rows recorded, why
    the run ended early (``END_*``, 0: it did not), the index of the robot that
    ended it and when; ``rec.info`` holds the numbers the report of that end needs."""
    dt = setup.dt
    for k in range(setup.n_rows):
        t = k * dt
        own_states(setup, work)
        decide_links(setup, work, k)
        known = select_neighbours(setup, work, k, t)
        local = phase1(setup, work, k, known)
        end, robot, lyap = phase2(setup, work, rec, k, t, known, local)
        if end:
            return k, end, robot, t
        record_row(setup, work, rec, k, lyap)
        if k == setup.n_rows - 1:
            if setup.drive[0] == DRIVE_TORQUE_LOOP:
                last_loop_torques(setup, work, rec, k, t)
            break
        end, robot = advance_all(setup, work, rec, k, t)
        if end:
            return k + 1, end, robot, (k + 1) * dt
    return setup.n_rows, 0, -1, 0.0


@kernel
def own_states(setup, work):
    """Each robot's state as its controller reads it: the heading through the
    quaternion of its odometry."""
    plant, plant_state, own = setup.plant, work.plant_state, work.own
    for i in range(len(own)):
        s = plant_state[i]
        v, w = body_speeds(plant[i], s[3], s[4])
        own[i, 0] = s[0]
        own[i, 1] = s[1]
        own[i, 2] = measured_yaw(s[2])
        own[i, 3] = v
        own[i, 4] = w


@kernel
def decide_links(setup, work, k):
    """The range relay's decision of period ``k`` (:class:`formation_network.radio.
    RadioLinks`): link ``j -> i`` up while ``j`` is within ``i``'s radius, unless lost;
    and what every robot sends in ``k``."""
    slot = k % (setup.delay + 1)
    own, rc, ids, up = work.own, setup.rc, setup.ids, work.up[slot]
    lossy = setup.loss > 0.0
    for i in range(len(own)):
        for j in range(len(own)):
            link = i != j and hears_xy(own[i, 0], own[i, 1], own[j, 0], own[j, 1], rc[i])
            if link and lossy:
                link = not link_lost(setup.seed, int(ids[j]), int(ids[i]), k, setup.loss)
            up[i, j] = link
    sent = work.sent_state[slot]
    for i in range(len(own)):
        for c in range(5):
            sent[i, c] = own[i, c]


@kernel
def select_neighbours(setup, work, k, t):
    """Every robot's neighbours at ``t`` (:meth:`formation_controller.neighbours.
    NeighbourMemory.select` in lockstep), in ascending id order: per robot a list of
    ``(j, heard, ahead, state, terms)``, ``j`` the neighbour's index, ``heard``
    whether it was heard this period (its ``terms`` then come in phase 2), ``ahead``
    how far its state was advanced [s]."""
    delay = setup.delay
    sent_t = (k - delay) * setup.dt
    up = work.up[(k - delay) % (delay + 1)]
    sent_state = work.sent_state[(k - delay) % (delay + 1)]
    own, mem_has, mem_t = work.own, work.mem_has, work.mem_t
    mem_state, mem_terms = work.mem_state, work.mem_terms
    hold, bound, predict = setup.hold_s, setup.speed_bound, setup.predict
    known = []
    for i in range(len(own)):
        o = row5(own[i])
        mine = [(0, False, 0.0, o, _ZERO9) for _ in range(0)]
        for j in range(len(own)):
            if j == i:
                continue
            if k >= delay and up[i, j]:
                ahead = ahead_s(t - sent_t, predict)
                mine.append((j, True, ahead, advanced_state(row5(sent_state[j]), ahead), _ZERO9))
                continue
            if not mem_has[i, j]:
                continue
            t_j = mem_t[i, j]
            kept = row5(mem_state[i, j])
            rule = recall_rule(t, True, t_j, False, 0.0, hold, hold, predict)
            if rule == RECALL_NONE or not range_kept(t, o[0], o[1], o[3], t_j, kept[0], kept[1],
                                                     kept[3], bound, setup.rc[i]):
                mem_has[i, j] = False
                continue
            ahead = ahead_s(t - t_j, predict)
            state = advanced_state(kept, ahead)
            if beyond_b(o[0], o[1], state[0], state[1], setup.pair_b[i, j]):
                continue
            mine.append((j, False, ahead, state, advanced_terms(row9(mem_terms[i, j]), ahead)))
        known.append(mine)
    return known


@kernel
def phase1(setup, work, k, known):
    """Phase 1 of every robot (the law's :func:`~formation_controller.law.phase1_terms`
    or a baseline's :func:`~formation_controller.baselines.baseline_phase1`); the
    shared terms go out in period ``k``'s broadcast. Returns per robot its result
    (:func:`law_phase1`)."""
    ref = row14(setup.ref[k])
    own, pair_a, pair_b, offset = work.own, setup.pair_a, setup.pair_b, setup.offset
    phi_e_of, has_phi_e = work.phi_e, work.has_phi_e
    sent_terms = work.sent_terms[k % (setup.delay + 1)]
    local = []
    for i in range(len(own)):
        rows = [(nb[3][0], nb[3][1], nb[3][2], nb[3][3], nb[3][4], pair_a[i, nb[0]],
                 pair_b[i, nb[0]]) for nb in known[i]]
        state = row5(own[i])
        if setup.law_kind != PAPER_LAW:
            v, w, _, ex, ey, phi_e, goal = baseline_phase1(
                setup.base_kind, state, ref, offset[i, 0], offset[i, 1], setup.base_gains, rows,
                phi_e_of[i], has_phi_e[i])
            result = (-1, (ex, ey, 0.0, 0.0, ref[8], v, 0.0, 0.0, 0.0), phi_e, _ZERO4, _ZERO44,
                      0.0, 0.0, goal, [_ZERO11 for _ in range(0)], w, 0.0, 0.0)
        else:
            result = law_phase1(setup, i, state, ref, rows, phi_e_of[i], has_phi_e[i])
        shared = result[1]
        for c in range(9):
            sent_terms[i, c] = shared[c]
        phi_e_of[i] = result[2]
        has_phi_e[i] = True
        local.append(result)
    return local


@kernel
def law_phase1(setup, i, state, ref, rows, phi_e_prev, has_prev):
    """Robot ``i``'s phase 1 of the paper's law: ``(inside, shared, phi_e, grad_A,
    hess_A, alpha_phi_dot, beta_sum, goal, pairs, w, x, a)`` (those of
    :func:`~formation_controller.law.phase1_terms`; ``w`` 0: a baseline's set point).
    A neighbour within ``a_ij`` (``inside`` its index, else -1; ``x`` and ``a`` the
    halves of its squared distance and of ``a_ij^2``) stops the robot in phase 2;
    what it broadcasts is then what the law has without neighbours, as the runtime
    does."""
    off = setup.offset[i]
    (inside, shared, phi_e, grad, hess, apd, beta_sum, goal,
     pairs) = phase1_terms(state, ref, off[0], off[1], setup.k0, setup.p, setup.q,
                           setup.bump_scale, rows, phi_e_prev, has_prev)
    if inside < 0:
        return inside, shared, phi_e, grad, hess, apd, beta_sum, goal, pairs, 0.0, 0.0, 0.0
    dx = state[0] - rows[inside][0]
    dy = state[1] - rows[inside][1]
    a = rows[inside][5]
    (_, shared, phi_e, grad, hess, apd, beta_sum, goal,
     pairs) = phase1_terms(state, ref, off[0], off[1], setup.k0, setup.p, setup.q,
                           setup.bump_scale, rows[:0], phi_e_prev, has_prev)
    return (inside, shared, phi_e, grad, hess, apd, beta_sum, goal, pairs, 0.0,
            0.5 * (dx * dx + dy * dy), 0.5 * a * a)


@kernel
def row14(a):
    """A reference row as a tuple (:data:`formation_common.values.REFERENCE_FIELDS`)."""
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12],
            a[13])


@kernel
def heard_terms(setup, work, k, mine):
    """The phase-1 terms of a robot's neighbours ``mine`` (:func:`select_neighbours`):
    those heard this period from their broadcast, advanced as their state was."""
    sent_terms = work.sent_terms[(k - setup.delay) % (setup.delay + 1)]
    return [advanced_terms(row9(sent_terms[nb[0]]), nb[2]) if nb[1] else nb[4] for nb in mine]


@kernel
def phase2(setup, work, rec, k, t, known, local):
    """Phase 2 of every robot, in id order, with the runtime's stop rules, each
    followed by the broadcasts it remembers; returns ``(end, robot, phi_II)``:
    ``END_*`` if a robot stops (which ends the run) and its index."""
    lyap = 0.0
    for i in range(len(setup.ids)):
        result = local[i]
        if result[0] >= 0:
            rec.info[0] = result[0]
            rec.info[1] = result[10]
            rec.info[2] = result[11]
            rec.info[3] = known[i][result[0]][0]
            return END_VIOLATION, i, 0.0
        if setup.law_kind != PAPER_LAW:
            sent = (0.0, 0.0, result[1][5], result[9])
            if not all_finite(sent):
                return not_finite(rec, sent), i, 0.0
            keep_command(work, rec, i, k, sent)
            for c in range(6):
                rec.theta_hat[k, i, c] = 0.0
            lyap = math.nan
        else:
            end, share = law_phase2(setup, work, rec, i, k, t, heard_terms(setup, work, k, known[i]),
                                    result)
            if end:
                return end, i, 0.0
            lyap += share
        rec.phi_e[k, i] = result[2]
        hear_broadcasts(setup, work, i, k)
    return 0, -1, lyap


@kernel
def law_phase2(setup, work, rec, i, k, t, terms, result):
    """Robot ``i``'s phase 2 of the paper's law with its neighbours' ``terms`` and its
    phase-1 ``result``: the kinematic command to its torque loop, or the torques and
    the estimate's step; returns ``(end, share)``: its term of phi_II."""
    own = row5(work.own[i])
    _, shared, phi_e, grad, hess, apd, beta_sum, goal, pairs, _, _, _ = result
    command = kinematic_terms((own[2], own[4]), row14(setup.ref[k]), shared, phi_e, grad, hess,
                              apd, pairs, terms, setup.k_phi)
    varpi = (own[3] - command[0], own[4] - command[1])
    if setup.drive[i] == DRIVE_TORQUE_LOOP:
        if not all_finite(command):
            return not_finite(rec, command), 0.0
        status, _ = command_status(t, command, setup.loop_bounds)
        if status == 0:
            # Refused (beyond the loop's bounds), the loop keeps the set point it had.
            for c in range(7):
                work.loop_cmd[i, c] = command[c]
            work.loop_tk[i] = t
            accept(work, i, k, 0.0, 0.0)
        used = row6(work.loop_theta[i])
    else:
        theta = work.theta[i]
        used = row6(theta)
        tau_right, tau_left, rate, varpi = law_torques(
            own[3], own[4], own[2], command, setup.l_diag, setup.gamma, setup.rb[i, 0],
            setup.rb[i, 1], used)
        dt = setup.dt
        new = (used[0] + dt * rate[0], used[1] + dt * rate[1], used[2] + dt * rate[2],
               used[3] + dt * rate[3], used[4] + dt * rate[4], used[5] + dt * rate[5])
        sent = (tau_right, tau_left, shared[5], command[1])
        if not (all_finite(sent) and all_finite(new)):
            return not_finite(rec, sent), 0.0
        for c in range(6):
            theta[c] = new[c]
        keep_command(work, rec, i, k, sent)
    for c in range(6):
        rec.theta_hat[k, i, c] = used[c]
    return 0, robot_lyapunov(lyapunov_share(goal, beta_sum, phi_e), varpi, used,
                             setup.mbar[i], setup.theta_true[i], setup.inv_gamma)


@kernel
def not_finite(rec, values):
    """A non-finite command: the robot stops (``rec.info`` keeps what it was, its
    length last)."""
    for c in range(len(values)):
        rec.info[c] = values[c]
    rec.info[len(rec.info) - 1] = len(values)
    return END_NOT_FINITE


@kernel
def keep_command(work, rec, i, k, sent):
    """Robot ``i``'s command of period ``k``, ``(tau_right, tau_left, alpha_v,
    alpha_w)``: the trace's torque."""
    for c in range(4):
        work.command[i, c] = sent[c]
    rec.torque[k, i, 0] = sent[0]
    rec.torque[k, i, 1] = sent[1]


@kernel
def hear_broadcasts(setup, work, i, k):
    """Robot ``i`` remembers the broadcasts delivered in period ``k`` that are the
    newest of their sender (:meth:`formation_controller.neighbours.NeighbourMemory.
    hear_broadcast`)."""
    if k < setup.delay:
        return
    sent_t = (k - setup.delay) * setup.dt
    slot = (k - setup.delay) % (setup.delay + 1)
    up, has, stamp = work.up[slot, i], work.mem_has[i], work.mem_t[i]
    states, terms = work.mem_state[i], work.mem_terms[i]
    sent_state, sent_terms = work.sent_state[slot], work.sent_terms[slot]
    for j in range(len(up)):
        if not up[j] or (has[j] and sent_t < stamp[j]):
            continue
        has[j] = True
        stamp[j] = sent_t
        for c in range(5):
            states[j, c] = sent_state[j, c]
        for c in range(9):
            terms[j, c] = sent_terms[j, c]


@kernel
def record_row(setup, work, rec, k, lyap):
    """Row ``k`` of the trace (the torques and estimates came in phase 2)."""
    ref = setup.ref[k]
    for i in range(len(setup.ids)):
        own = work.own[i]
        rec.x[k, i] = own[0]
        rec.y[k, i] = own[1]
        rec.yaw[k, i] = work.plant_state[i, 2]
        rec.v[k, i] = own[3]
        rec.w[k, i] = own[4]
        rec.x_ref[k, i] = ref[0] + setup.offset[i, 0]
        rec.y_ref[k, i] = ref[1] + setup.offset[i, 1]
    rec.heading_ref[k] = ref[8]
    rec.lyapunov[k] = lyap
