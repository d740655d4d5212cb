"""Some seeds of every cell also as real trials: lockstep (``--distributed K``), to show
they equal their centralized runs, and realtime (``--live K``), to measure the live
success rate beside the simulated one.

Each trial is ``formation_trials.programs.run`` on the run's scenario file with the
run's radio, one after another (a trial's processes take the machine), in the study
directory's ``trials/<mode>/<run_id>``, with the ROS_DOMAIN_ID of the environment.
Its metrics.json gives the same three counts as a centralized run; a lockstep trial
is also compared, sample by sample, with the centralized simulation of the same
task. Each row goes into the journal ``trials.jsonl`` as it finishes.
"""

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import yaml

from formation_lab.scenario import parse_scenario
from formation_lab.simulation import make_radio, simulate
from formation_lab.metrics import sample_rows
from formation_lab.samples import read_samples_csv

#: The journal of finished trials in a study directory.
TRIALS_JOURNAL = 'trials.jsonl'
#: What ``--distributed`` and ``--live`` run.
MODES = ('lockstep', 'realtime')
# The run program's exit status for a clean trial and for a collision or divergence;
# anything else means the trial itself failed to run.
_CLEAN, _UNSAFE = 0, 1


def trial_tasks(tasks, per_cell):
    """The first ``per_cell`` seeds of every cell of ``tasks``."""
    out, taken = [], {}
    for task in sorted(tasks, key=lambda t: (t['cell'], t['seed'])):
        if taken.get(task['cell'], 0) < per_cell:
            taken[task['cell']] = taken.get(task['cell'], 0) + 1
            out.append(task)
    return out


def largest_difference(task, samples_path):
    """Largest position difference [m] between a trial's samples.csv and the
    centralized simulation of ``task``, over every robot and sample; inf when the
    sample counts differ."""
    scenario = parse_scenario(task['scenario'], source=task['run_id'])
    radio = task['radio']
    trace = simulate(scenario, radio=make_radio(scenario, radio['delay_s'], radio['loss'],
                                                radio['seed']))
    central = {}
    for row in sample_rows(trace):
        central.setdefault(row['id'], []).append((row['x'], row['y']))
    trial = read_samples_csv(samples_path)
    worst = 0.0
    for rid, points in central.items():
        if rid not in trial or len(trial[rid]['x']) != len(points):
            return math.inf
        xy = np.array(points)
        worst = max(worst, float(np.max(np.hypot(trial[rid]['x'] - xy[:, 0],
                                                 trial[rid]['y'] - xy[:, 1]))))
    return worst


def run_trial(task, mode, folder, timeout_s):
    """Run ``task`` as a ``mode`` trial in ``folder``; returns its row.

    The row holds ``mode``, ``run_id``, ``cell``, ``seed``, ``exit_status``,
    ``collided``, ``diverged``, ``converged``, ``success`` (as for a centralized run;
    all false when the trial did not run to its end), ``final_position_error_m``,
    ``min_clearance_m``, ``difference_m`` (lockstep: :func:`largest_difference`;
    realtime: None), ``error`` (the end of the trial's stderr when it failed to run)
    and ``wall_time_s``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    scenario_path = folder / 'scenario.yaml'
    scenario_path.write_text(yaml.safe_dump(task['scenario'], sort_keys=False), encoding='utf-8')
    radio = task['radio']
    command = [sys.executable, '-m', 'formation_trials.programs.run', str(scenario_path),
               '--out', str(folder / 'trial'), '--force', '--quiet', '--no-bag',
               '--loss', repr(radio['loss']), '--delay-s', repr(radio['delay_s']),
               '--seed', str(radio['seed'])]
    if mode == 'realtime':
        command.append('--realtime')
    start = time.perf_counter()
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s,
                              env=os.environ.copy(), check=False)
        status, stderr = done.returncode, done.stderr
    except subprocess.TimeoutExpired as err:
        status, stderr = None, f'no end within {timeout_s:g} s; {err.stderr or ""}'
    row = {'mode': mode, 'run_id': task['run_id'], 'cell': task['cell'], 'seed': task['seed'],
           'exit_status': status, 'collided': False, 'diverged': False, 'converged': False,
           'success': False, 'final_position_error_m': None, 'min_clearance_m': None,
           'difference_m': None, 'error': ''}
    metrics_path = folder / 'trial' / 'metrics.json'
    if status in (_CLEAN, _UNSAFE) and metrics_path.is_file():
        metrics = json.loads(metrics_path.read_text(encoding='utf-8'))
        error = metrics['final_position_error_m']
        row.update(collided=metrics['collisions'] > 0, diverged=bool(metrics['diverged']),
                   converged=error is not None and error < task['success_error_m'],
                   final_position_error_m=error, min_clearance_m=metrics['min_clearance_m'])
        row['success'] = not row['collided'] and not row['diverged'] and row['converged']
        if mode == 'lockstep':
            row['difference_m'] = largest_difference(task, folder / 'trial' / 'samples.csv')
    else:
        row['error'] = (stderr or '')[-2000:]
    row['wall_time_s'] = time.perf_counter() - start
    return row


def run_trials(modes, out, journal_path, timeout_s=None, progress=print):
    """Run the tasks of each ``(mode, tasks)`` pair of ``modes``, one at a time, in the
    study directory ``out``, skipping those already in the journal; returns every row
    (the journal's and the new ones)."""
    done = {}
    if os.path.exists(journal_path):
        with open(journal_path, encoding='utf-8') as handle:
            for line in handle:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    break
                done[(row['mode'], row['run_id'])] = row
    rows = list(done.values())
    with open(journal_path, 'a', encoding='utf-8') as journal:
        for mode, chosen in modes:
            for task in chosen:
                if (mode, task['run_id']) in done:
                    continue
                duration = float(task['scenario']['duration_s'])
                limit = timeout_s if timeout_s is not None else 120.0 + 30.0 * duration
                row = run_trial(task, mode, out / 'trials' / mode / task['run_id'], limit)
                journal.write(json.dumps(row) + '\n')
                journal.flush()
                os.fsync(journal.fileno())
                rows.append(row)
                progress(f'study: {mode} trial {task["run_id"]}: '
                         f'{"success" if row["success"] else "failure"}'
                         + (f', {row["difference_m"]:.3g} m from its centralized run'
                            if row['difference_m'] is not None else '')
                         + (f' (exit {row["exit_status"]})' if row['error'] else ''))
    return rows
