"""Running a study's tasks: one run in a worker, many in parallel, each row kept as
it finishes.

A run parses its scenario, simulates it centrally with the cell's radio and the
seed's loss draws, on the task's engine (:func:`formation_lab.fast_engine.simulate_on`:
``fast`` by default, the compiled centralized simulation, or ``reference``, the one
that drives the per-robot runtimes; both give the same bits), and turns :func:`formation_lab.metrics.compute_metrics` into
one flat row. The rows go, in the order runs finish, one JSON line each, into the
study's journal (``runs.jsonl``), flushed and synced before the next is taken, so
an interrupted study loses no finished run and ``--resume`` skips them.

The runs are spread by joblib over worker processes (``loky`` by default, or any
joblib backend by name, Ray registered from ray); ``dask`` sends each run to a Dask
cluster as a future of its client (:func:`dask_results`).
"""

import json
import math
import os
import time

import numpy as np
from joblib import Parallel, delayed, parallel_config
from tqdm import tqdm

from formation_lab.scenario import parse_scenario
from formation_lab.fast_engine import compiled_run, simulate_on
from formation_lab.metrics import compute_metrics
from formation_studies.agent_figures import agent_figures, pair_bounds

#: The journal of finished runs in a study directory.
JOURNAL = 'runs.jsonl'
#: Columns that differ between two runs of the same study (everything else is equal).
WALL_COLUMNS = ('wall_time_s',)


def control_effort(trace):
    """Mean over robots of the integral of ``tau_R^2 + tau_L^2`` [N^2 m^2 s] of the
    wheel torques the robots applied (``trace.applied_torque``: whatever drives the
    wheels, the law, the torque loop or a velocity loop), each period's first
    torque taken over the period (the last row holds no period)."""
    if len(trace.t) < 2:
        return 0.0
    dt = float(trace.t[1] - trace.t[0])
    squared = np.sum(trace.applied_torque[:-1] ** 2, axis=2)
    return float(np.mean(np.sum(squared, axis=0)) * dt)


def run_task(task):
    """Run one task (:func:`formation_studies.tasks.build_tasks`); returns its row.

    The row holds ``run_id``, ``cell``, ``label``, every factor, ``seed``, ``draws``,
    every scalar of metrics.json (``min_clearance_pair`` as text ``"i-j"``,
    ``diverged`` as a bool with ``diverged_reason`` and ``diverged_t_s`` beside it),
    ``control_effort``, the per-agent figures
    (:func:`formation_studies.agent_figures.agent_figures`), the three counts
    ``collided``, ``diverged`` and ``converged`` (final position error below
    ``success_error_m``), ``success`` (all three right) and ``wall_time_s``.
    """
    start = time.perf_counter()
    scenario = parse_scenario(task['scenario'], source=task['run_id'])
    radio = task['radio']
    trace = simulate_on(task.get('engine', 'fast'), scenario, radio['delay_s'], radio['loss'],
                        radio['seed'])
    metrics = compute_metrics(trace)
    row = {'run_id': task['run_id'], 'cell': task['cell'], 'label': task['label'],
           **task['factors'], 'seed': task['seed'], 'draws': task['draws'],
           'engine': task.get('engine', 'fast')}
    row.update(flat_metrics(metrics))
    row['control_effort'] = control_effort(trace)
    row.update(agent_figures(trace, pair_bounds(scenario), task['success_error_m']))
    error = metrics['final_position_error_m']
    row['collided'] = metrics['collisions'] > 0
    row['converged'] = error is not None and error < task['success_error_m']
    row['success'] = not row['collided'] and not row['diverged'] and row['converged']
    row['wall_time_s'] = time.perf_counter() - start
    return row


def flat_metrics(metrics):
    """The scalars of ``metrics`` (metrics.json), lists and mappings made flat."""
    out = {}
    for key, value in metrics.items():
        if key == 'diverged':
            out['diverged'] = bool(value)
            out['diverged_reason'] = value['reason'] if value else ''
            out['diverged_t_s'] = value['t_s'] if value else None
        elif key == 'min_clearance_pair':
            out[key] = '' if value is None else '-'.join(str(i) for i in value)
        elif key == 'torque_limit_hits_per_robot':
            out[key] = json.dumps(value, sort_keys=True)
        elif key == 'robots':
            out['robot_count'] = len(value)
        else:
            out[key] = value
    return out


def read_journal(path):
    """The rows in the journal at ``path`` (none if it does not exist). A last line cut
    short by an interruption is dropped: that run is simply done again."""
    rows = []
    if not os.path.exists(path):
        return rows
    with open(path, encoding='utf-8') as handle:
        for line in handle:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                break
    return rows


def drop_cut_line(path):
    """Cut the journal at ``path`` after its last whole line, so rows appended next do
    not run into a line an interruption cut short."""
    if not os.path.exists(path):
        return
    with open(path, 'rb+') as handle:
        data = handle.read()
        if data and not data.endswith(b'\n'):
            handle.truncate(data.rfind(b'\n') + 1)


def use_backend(name):
    """Make joblib backend ``name`` usable: ``loky``, ``threading`` and
    ``multiprocessing`` are built in; ``ray`` is registered from ray (installed
    separately). ``dask`` is not joblib's (:func:`dask_results`)."""
    if name == 'ray':
        from ray.util.joblib import register_ray
        register_ray()


def dask_client():
    """A ``dask.distributed.Client`` of the scheduler at ``$DASK_SCHEDULER_ADDRESS``,
    or of a local cluster without it."""
    from dask.distributed import Client
    address = os.environ.get('DASK_SCHEDULER_ADDRESS')
    return Client(address) if address else Client()


def dask_results(client, tasks):
    """The rows of ``tasks`` run on ``client``'s cluster, as they finish.

    The client's own futures, one run each, not joblib's Dask backend: that backend
    (joblib 1.6.0) calls Parallel back only for a task that returned, so Parallel
    waits forever for one the scheduler failed (KilledWorker, after
    ``distributed.scheduler.allowed-failures`` deaths of its workers); and on a
    cluster of one worker thread joblib runs every task here, in the client. A dead
    worker's runs are run again by the scheduler; one given up on raises here. The
    cluster's threads set how many run at once.
    """
    from dask.distributed import as_completed
    return (future.result() for future in as_completed(client.map(run_task, tasks, pure=False)))


def joblib_results(tasks, workers, backend):
    """The rows of ``tasks`` run by joblib ``backend`` on ``workers`` jobs, as they finish."""
    use_backend(backend)
    with parallel_config(backend=backend, n_jobs=workers):
        yield from Parallel(return_as='generator_unordered')(
            delayed(run_task)(task) for task in tasks)


def run_tasks(tasks, journal_path, workers, backend='loky', progress=True):
    """Run ``tasks`` in parallel, appending each row to the journal as it finishes.

    Parameters
    ----------
    tasks : list of dict
    journal_path : str or os.PathLike
    workers : int
        Parallel jobs (joblib's ``n_jobs``; -1 for every core); not used by ``'dask'``,
        whose cluster runs a task on every worker thread.
    backend : str
        A joblib backend name (:func:`use_backend`), or ``'dask'``
        (:func:`dask_results`).
    progress : bool
        Show a progress bar with the estimated time left (on stderr).

    Returns
    -------
    list of dict
        The rows of ``tasks``, in the order they finished.
    """
    rows = []
    if not tasks:
        return rows
    drop_cut_line(journal_path)
    if any(task.get('engine', 'fast') == 'fast' for task in tasks):
        # Compiled here first, the workers load it from numba's cache.
        compiled_run()
    client = dask_client() if backend == 'dask' else None
    try:
        results = (dask_results(client, tasks) if client is not None
                   else joblib_results(tasks, workers, backend))
        with open(journal_path, 'a', encoding='utf-8') as journal:
            for row in tqdm(results, total=len(tasks), disable=not progress, unit='run',
                            smoothing=0.1):
                journal.write(json.dumps(_json_ready(row)) + '\n')
                journal.flush()
                os.fsync(journal.fileno())
                rows.append(row)
    finally:
        if client is not None:
            client.close()
    return rows


def _json_ready(row):
    """``row`` with non-finite floats as None (JSON has no NaN)."""
    return {key: None if isinstance(value, float) and not math.isfinite(value) else value
            for key, value in row.items()}
