"""Figures of merit of one trial, computed from its :class:`~.trace.Trace` alone.

Every way of running a scenario (centralized simulation, distributed nodes) ends in a
Trace, so the numbers in ``metrics.json`` and the rows of ``samples.csv`` mean the same
thing whichever produced them. Nothing here imports rclpy or ROS message types.
"""

import math
from collections.abc import Iterator

import numpy as np

from formation_lab.trace import Trace

#: A robot has converged once its position error stays below this [m] (issue 2).
CONVERGENCE_THRESHOLD_M = 0.1

#: Columns of ``samples.csv``, in order.
SAMPLE_COLUMNS = ('t', 'id', 'x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref')


def wrap_angle(angle):
    """Wrap angles to the half-open interval (-pi, pi].

    Parameters
    ----------
    angle : float or array_like
        Angles [rad], any real value.

    Returns
    -------
    float or ndarray
        The same angles in (-pi, pi]; ``-pi`` maps to ``pi``.
    """
    # pi - mod(pi - a, 2 pi) lands in (-pi, pi] because mod lands in [0, 2 pi).
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def position_errors(trace: Trace) -> np.ndarray:
    """Distance of every robot from its own reference, |q_i - q_id|.

    Parameters
    ----------
    trace : Trace
        The trial.

    Returns
    -------
    ndarray, shape (K, N)
        Position errors [m].
    """
    return np.hypot(trace.x - trace.x_ref, trace.y - trace.y_ref)


def heading_errors(trace: Trace) -> np.ndarray:
    """Absolute heading error of every robot against the common reference heading.

    Parameters
    ----------
    trace : Trace
        The trial.

    Returns
    -------
    ndarray, shape (K, N)
        |wrap(yaw_i - phi_od)| [rad], in [0, pi].
    """
    return np.abs(wrap_angle(trace.yaw - trace.heading_ref[:, None]))


def pairwise_clearance(trace: Trace) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Clearance |q_i - q_j| - R_i - R_j of every unordered pair at every period.

    Parameters
    ----------
    trace : Trace
        The trial.

    Returns
    -------
    pairs : list of (int, int)
        Robot ids ``(id_i, id_j)`` with ``id_i < id_j``, one per column.
    clearance : ndarray, shape (K, P)
        Clearances [m]; ``P = N (N - 1) / 2`` columns, none for one robot.
    """
    first, second = np.triu_indices(len(trace.robot_ids), k=1)
    distance = np.hypot(trace.x[:, first] - trace.x[:, second],
                        trace.y[:, first] - trace.y[:, second])
    radii = trace.safety_radius[first] + trace.safety_radius[second]
    pairs = [(int(trace.robot_ids[i]), int(trace.robot_ids[j])) for i, j in zip(first, second)]
    return pairs, distance - radii


def sample_indices(trace: Trace) -> np.ndarray:
    """Periods that go into ``samples.csv``.

    Every ``trace.sample_every``-th period from period 0, plus the last recorded
    period when the run diverged, so the state where it stopped is always kept.

    Parameters
    ----------
    trace : Trace
        The trial.

    Returns
    -------
    ndarray of int
        Ascending period indices.
    """
    if trace.sample_every < 1:
        raise ValueError(f'sample_every must be a positive integer, got {trace.sample_every!r}')
    periods = len(trace.t)
    indices = np.arange(0, periods, trace.sample_every)
    if trace.diverged is not None and periods > 0 and indices[-1] != periods - 1:
        indices = np.append(indices, periods - 1)
    return indices


def sample_rows(trace: Trace) -> Iterator[dict]:
    """Rows of ``samples.csv``: one per robot per sampled period.

    Parameters
    ----------
    trace : Trace
        The trial.

    Yields
    ------
    dict
        Keys :data:`SAMPLE_COLUMNS`; ``id`` is an int, the rest python floats in SI
        units, ``yaw`` wrapped to (-pi, pi].

    Raises
    ------
    ValueError
        If a sampled value is not finite: the producer must stop recording before
        that (a NaN must never reach the outputs).
    """
    yaw = wrap_angle(trace.yaw)
    for k in sample_indices(trace):
        for n, robot_id in enumerate(trace.robot_ids):
            row = {
                't': float(trace.t[k]),
                'id': int(robot_id),
                'x': float(trace.x[k, n]),
                'y': float(trace.y[k, n]),
                'yaw': float(yaw[k, n]),
                'v': float(trace.v[k, n]),
                'w': float(trace.w[k, n]),
                'x_ref': float(trace.x_ref[k, n]),
                'y_ref': float(trace.y_ref[k, n]),
            }
            bad = [name for name, value in row.items() if not math.isfinite(value)]
            if bad:
                raise ValueError(f'robot {robot_id} at t = {row["t"]} s has non-finite '
                                 f'{", ".join(bad)}; the trace must end before that period')
            yield row


def convergence_time(t: np.ndarray, errors: np.ndarray, threshold: float) -> float | None:
    """First time from which every error stays below ``threshold`` to the end.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Times [s].
    errors : ndarray, shape (K, N)
        Errors of every robot at every time; a NaN counts as not converged.
    threshold : float
        Strict upper bound the errors must keep.

    Returns
    -------
    float or None
        The time, or None if the errors are not all below the threshold at the end.
    """
    # NaN < threshold is False, so an unknown error never passes for converged.
    below = np.all(errors < threshold, axis=1)
    if len(below) == 0 or not below[-1]:
        return None
    above = np.flatnonzero(~below)
    first = 0 if len(above) == 0 else above[-1] + 1
    return float(t[first])


def compute_metrics(trace: Trace) -> dict:
    """The content of ``metrics.json`` for one trial.

    Parameters
    ----------
    trace : Trace
        The trial, with at least one recorded period.

    Returns
    -------
    dict
        JSON-ready (python scalars, lists and dicts; None instead of NaN) with keys
        ``min_clearance_m``, ``min_clearance_pair``, ``min_clearance_t_s``,
        ``collisions``, ``final_position_error_m``, ``final_heading_error_rad``,
        ``convergence_time_s``, ``lyapunov_initial``, ``lyapunov_final``,
        ``lyapunov_max_increase``, ``lyapunov_max_increase_relative``,
        ``lyapunov_applies``, ``torque_limit_hits``, ``torque_limit_hits_per_robot``
        (keyed by the id as a string, as JSON objects are), ``diverged``,
        ``duration_s``, ``periods``, ``robots``.

    Raises
    ------
    ValueError
        If the trace holds no period.
    """
    periods = len(trace.t)
    if periods == 0:
        raise ValueError('the trace holds no recorded period')

    pairs, clearance = pairwise_clearance(trace)
    min_clearance = min_pair = min_t = None
    if np.isfinite(clearance).any():
        k, p = np.unravel_index(np.nanargmin(clearance), clearance.shape)
        min_clearance = float(clearance[k, p])
        min_pair = list(pairs[p])
        min_t = float(trace.t[k])

    position = position_errors(trace)
    heading = heading_errors(trace)
    lyapunov = _lyapunov_metrics(trace.lyapunov)
    hits = np.asarray(trace.torque_limit_hits, dtype=int)

    metrics = {
        'min_clearance_m': min_clearance,
        'min_clearance_pair': min_pair,
        'min_clearance_t_s': min_t,
        'collisions': int(np.count_nonzero(clearance <= 0.0)),
        'final_position_error_m': _finite_or_none(np.max(position[-1])),
        'final_heading_error_rad': _finite_or_none(np.max(heading[-1])),
        'convergence_time_s': convergence_time(trace.t, position, CONVERGENCE_THRESHOLD_M),
        'lyapunov_applies': bool(trace.lyapunov_applies),
        'torque_limit_hits': int(hits.sum()),
        'torque_limit_hits_per_robot': {str(int(i)): int(n) for i, n in zip(trace.robot_ids, hits)},
        'diverged': False if trace.diverged is None else _plain(trace.diverged),
        'duration_s': float(trace.t[-1]),
        'periods': periods,
        'robots': [int(i) for i in trace.robot_ids],
    }
    metrics.update(lyapunov)
    return metrics


def _lyapunov_metrics(lyapunov: np.ndarray) -> dict:
    """Initial and final phi_II and its largest rise between consecutive periods."""
    initial = _finite_or_none(lyapunov[0])
    max_increase = None
    if np.isfinite(lyapunov).any():
        rises = np.diff(lyapunov)
        # A rise is only known between two periods that both have a value.
        max_increase = float(rises[np.isfinite(rises)].max(initial=0.0))
    relative = None
    if max_increase is not None and initial is not None and initial != 0.0:
        relative = max_increase / initial
    return {
        'lyapunov_initial': initial,
        'lyapunov_final': _finite_or_none(lyapunov[-1]),
        'lyapunov_max_increase': max_increase,
        'lyapunov_max_increase_relative': relative,
    }


def _finite_or_none(value) -> float | None:
    """A python float, or None where the value is NaN or infinite."""
    value = float(value)
    return value if math.isfinite(value) else None


def _plain(value):
    """Copy of ``value`` with numpy scalars and arrays turned into python ones, NaN into None."""
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(item) for item in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _finite_or_none(value)
    return value
