"""The safety figures the multi-agent literature reports, per agent and per run.

Barrier-certificate and learned-CBF studies (GCBF+ among them) count agents, not
runs: an agent is *safe* when it never comes within the safety distance of anyone,
it *finishes* when it ends within the success distance of its goal, and it
*succeeds* when both hold; beside them the smallest distance between two agents,
the agents that *deadlock* (at rest, far from their goals, for a while) and the
time the group takes to reach its goals. Here the goal of an agent is its slot of
the formation (a moving point), the safety distance of a pair is the law's ``a_ij``
and the success distance the study's ``success.final_position_error_m``.

A run that diverged ended early: none of its agents finishes, and the agent whose
controller stopped it on a neighbour within ``a_ij`` (the runtime's safety
violation, ``diverged['kind']``) counts as unsafe, since that period is not in the
trace. Everything else is judged on the recorded true states.
"""

import numpy as np

from formation_lab.metrics import convergence_time, position_errors

#: An agent is at rest below this forward speed [m/s] and yaw rate [rad/s].
REST_SPEED_MPS = 0.05
REST_YAW_RATE_RADPS = 0.05
#: ... and deadlocked when it stays at rest, outside its success distance, this long [s].
DEADLOCK_S = 5.0
#: The kind of the controller's stop that says a neighbour came within ``a_ij``.
SAFETY_VIOLATION = 'safety violation'


def pair_bounds(scenario):
    """``a_ij`` of every pair of ``scenario``'s robots (id order) as an N x N array, zero
    on the diagonal."""
    ids = [spec.id for spec in scenario.robots]
    bounds = np.zeros((len(ids), len(ids)))
    for m, i in enumerate(ids):
        for n, j in enumerate(ids):
            if i != j:
                bounds[m, n] = scenario.pair(i, j).a
    return bounds


def distances(trace):
    """Centre distance of every ordered pair at every period, shape (K, N, N)."""
    dx = trace.x[:, :, None] - trace.x[:, None, :]
    dy = trace.y[:, :, None] - trace.y[:, None, :]
    return np.hypot(dx, dy)


def unsafe_agents(trace, apart, bounds):
    """Which agents came within ``a_ij`` (``bounds``) of anyone, their centre distances
    being ``apart`` (:func:`distances`): bool array (N,)."""
    inside = apart <= bounds[None, :, :]
    n = len(trace.robot_ids)
    inside[:, np.arange(n), np.arange(n)] = False
    unsafe = inside.any(axis=(0, 2))
    diverged = trace.diverged or {}
    if diverged.get('kind') == SAFETY_VIOLATION:
        unsafe[list(trace.robot_ids).index(diverged['robot'])] = True
    return unsafe


def finished_agents(trace, success_error_m):
    """Which agents end within ``success_error_m`` of their slots, the run having
    reached its end: bool array (N,)."""
    error = np.hypot(trace.x[-1] - trace.x_ref[-1], trace.y[-1] - trace.y_ref[-1])
    return (error < success_error_m) & (trace.diverged is None)


def longest_run(flags, dt):
    """The longest stretch [s] of consecutive True in ``flags`` (K, N), per column."""
    longest = np.zeros(flags.shape[1])
    for n in range(flags.shape[1]):
        # The edges of the stretches: where the column, padded with False, changes.
        edges = np.flatnonzero(np.diff(np.concatenate(([False], flags[:, n], [False]))))
        if len(edges):
            longest[n] = np.max(edges[1::2] - edges[::2])
    return longest * dt


def deadlocked_agents(trace, success_error_m, deadlock_s=DEADLOCK_S):
    """Which agents stayed at rest outside their success distance for ``deadlock_s``
    or longer: bool array (N,)."""
    if len(trace.t) < 2:
        return np.zeros(len(trace.robot_ids), dtype=bool)
    error = position_errors(trace)
    stuck = ((np.abs(trace.v) < REST_SPEED_MPS) & (np.abs(trace.w) < REST_YAW_RATE_RADPS)
             & (error >= success_error_m))
    dt = float(trace.t[1] - trace.t[0])
    # A stretch of k periods spans (k - 1) dt; the tolerance keeps k dt = deadlock_s in.
    return longest_run(stuck, dt) - dt >= deadlock_s - 1e-9


def time_to_formation(trace, success_error_m):
    """The first time [s] from which every agent stays within ``success_error_m`` of its
    slot to the end, or None (never, or the run diverged)."""
    if trace.diverged is not None:
        return None
    return convergence_time(trace.t, position_errors(trace), success_error_m)


def agent_figures(trace, bounds, success_error_m, deadlock_s=DEADLOCK_S):
    """The per-run figures: ``agents``, ``agents_safe``, ``agents_finished``,
    ``agents_succeeded``, ``agents_deadlocked`` (counts), ``min_pair_distance_m``
    (None for one agent), ``time_to_formation_s`` (None where it never formed)."""
    apart = distances(trace)
    safe = ~unsafe_agents(trace, apart, bounds)
    finished = finished_agents(trace, success_error_m)
    n = len(trace.robot_ids)
    if n > 1:
        apart[:, np.arange(n), np.arange(n)] = np.inf
        smallest = float(apart.min())
    else:
        smallest = None
    return {'agents': n, 'agents_safe': int(safe.sum()), 'agents_finished': int(finished.sum()),
            'agents_succeeded': int((safe & finished).sum()),
            'agents_deadlocked': int(deadlocked_agents(trace, success_error_m, deadlock_s).sum()),
            'min_pair_distance_m': smallest,
            'time_to_formation_s': time_to_formation(trace, success_error_m)}
