"""Tables of a study: the runs, a summary per cell, and controllers compared on the
same seeds."""

import itertools

import numpy as np
import pandas as pd

from formation_studies.intervals import clustered_wilson_interval, wilson_interval

#: Metrics summarized by their median and interquartile range, per cell.
SPREAD_METRICS = ('min_clearance_m', 'convergence_time_s', 'control_effort',
                  'min_pair_distance_m', 'time_to_formation_s', 'wall_time_s')
#: Per-agent rates (:mod:`formation_studies.agent_figures`): the rate's name and the
#: per-run count of agents it counts.
AGENT_RATES = (('agent_safe', 'agents_safe'), ('agent_finish', 'agents_finished'),
               ('agent_success', 'agents_succeeded'))


def runs_table(rows, factor_columns):
    """The runs as a DataFrame sorted by cell and seed, so two runs of the same study
    give the same table whatever order the runs finished in."""
    table = pd.DataFrame(rows)
    table = table.sort_values(['cell', 'seed'], kind='stable').reset_index(drop=True)
    first = ['run_id', 'cell', 'label', *factor_columns, 'seed', 'draws', 'success',
             'collided', 'diverged', 'converged']
    return table[first + [column for column in table.columns if column not in first]]


def summary_table(runs, factor_columns):
    """One row per cell: counts, the success rate and its Wilson 95 % interval, the
    per-agent rates with their clustered intervals (:func:`agent_rates`), and the
    median and IQR (``q25``, ``q75``) of :data:`SPREAD_METRICS` over the runs that
    have the value (convergence time: the runs that converged)."""
    out = []
    for cell, group in runs.groupby('cell', sort=True):
        n = len(group)
        k = int(group['success'].sum())
        low, high = wilson_interval(k, n)
        row = {'cell': int(cell), 'label': group['label'].iloc[0]}
        row.update({factor: group[factor].iloc[0] for factor in factor_columns})
        row.update({'runs': n, 'successes': k, 'success_rate': k / n, 'success_low': low,
                    'success_high': high, 'collisions': int(group['collided'].sum()),
                    'divergences': int(group['diverged'].sum()),
                    'converged': int(group['converged'].sum())})
        row.update(agent_rates(group))
        for metric in SPREAD_METRICS:
            if metric not in group:
                continue
            values = pd.to_numeric(group[metric], errors='coerce').dropna().to_numpy(float)
            q25, median, q75 = (np.percentile(values, [25, 50, 75]) if len(values)
                                else (np.nan, np.nan, np.nan))
            row.update({f'{metric}_median': median, f'{metric}_q25': q25,
                        f'{metric}_q75': q75, f'{metric}_n': len(values)})
        out.append(row)
    return pd.DataFrame(out)


def agent_rates(group):
    """The per-agent figures of the runs in ``group`` (one cell): for each of
    :data:`AGENT_RATES` the rate over every agent of every run with its clustered
    Wilson 95 % interval (``_low``, ``_high``); runs with a deadlocked agent
    (``deadlock_runs``) and deadlocked agents (``deadlocked_agents``); the smallest
    distance between two agents of any run (``min_pair_distance_m``). Empty for runs
    without the figures (a journal written before they existed)."""
    if 'agents' not in group or group['agents'].isna().any():
        return {}
    sizes = group['agents'].astype(int).tolist()
    out = {'agents': sum(sizes)}
    for name, column in AGENT_RATES:
        counts = group[column].astype(int).tolist()
        low, high = clustered_wilson_interval(counts, sizes)
        out.update({f'{name}_rate': sum(counts) / sum(sizes), f'{name}_low': low,
                    f'{name}_high': high})
    deadlocked = group['agents_deadlocked'].astype(int)
    out.update({'deadlock_runs': int((deadlocked > 0).sum()),
                'deadlocked_agents': int(deadlocked.sum()),
                'min_pair_distance_m': pd.to_numeric(group['min_pair_distance_m'],
                                                     errors='coerce').min()})
    return out


def paired_comparison(runs, factor_columns):
    """Controllers compared on the same starts: for every other-factor setting and
    every pair of controllers A, B, the seeds where only A succeeded and where only B
    did (the discordant pairs a McNemar test counts). Empty without a controller
    factor."""
    if 'controller' not in factor_columns:
        return pd.DataFrame()
    others = [factor for factor in factor_columns if factor != 'controller']
    out = []
    groups = runs.groupby(others, sort=True) if others else [((), runs)]
    for key, group in groups:
        key = key if isinstance(key, tuple) else (key,)
        by = {name: frame.set_index('seed')['success']
              for name, frame in group.groupby('controller', sort=False)}
        for a, b in itertools.combinations(by, 2):
            joined = pd.concat([by[a], by[b]], axis=1, keys=['a', 'b'], join='inner')
            row = dict(zip(others, key))
            row.update({'controller_a': a, 'controller_b': b, 'seeds': len(joined),
                        'only_a': int((joined['a'] & ~joined['b']).sum()),
                        'only_b': int((~joined['a'] & joined['b']).sum()),
                        'both': int((joined['a'] & joined['b']).sum())})
            out.append(row)
    return pd.DataFrame(out)


def rate_by(runs, factors):
    """Success counts and Wilson intervals grouped by ``factors`` (a list)."""
    out = []
    for key, group in runs.groupby(factors, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        n = len(group)
        k = int(group['success'].sum())
        low, high = wilson_interval(k, n)
        out.append({**dict(zip(factors, key)), 'runs': n, 'successes': k,
                    'success_rate': k / n, 'success_low': low, 'success_high': high})
    return pd.DataFrame(out)
