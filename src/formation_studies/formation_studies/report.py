"""What a finished study writes: the tables, the figures, the failed runs' scenario
files with the command that reruns each alone, and ``report.md`` tying them together."""

import shlex
from datetime import datetime, timezone

import yaml

import pandas as pd

from formation_studies.agent_figures import DEADLOCK_S, REST_SPEED_MPS, REST_YAW_RATE_RADPS
from formation_studies.figures import write_figures
from formation_studies.intervals import wilson_interval
from formation_studies.runner import WALL_COLUMNS
from formation_studies.summary import paired_comparison, runs_table, summary_table

#: Directory of the failed runs' scenario files.
FAILED_DIR = 'failed'
#: The rerun commands of the failed runs, one a line.
RERUN_FILE = 'failed_runs.sh'
_SHOWN_FAILURES = 20


def rerun_command(task, scenario_path, out_dir):
    """The shell command that reruns ``task`` alone, from the project root."""
    radio = task['radio']
    return shlex.join(['./scripts/simulate', str(scenario_path), '--loss', repr(radio['loss']),
                       '--delay-s', repr(radio['delay_s']), '--seed', str(radio['seed']),
                       '--out', str(out_dir / 'rerun' / task['run_id']), '--force'])


def write_outputs(study, tasks, rows, factor_columns, out, machine='', trials=()):
    """Write every output of the finished study into ``out``.

    Parameters
    ----------
    study : formation_studies.study_spec.Study
    tasks : list of dict
        All tasks of the study.
    rows : list of dict
        One row per task (from this invocation and the journal).
    factor_columns : list of str
    out : pathlib.Path
    machine : str
        One line naming the machine, for the report.
    trials : sequence of dict
        Rows of real trials (:mod:`formation_studies.trials`), written to
        ``trials.csv`` and compared in the report.

    Returns
    -------
    tuple
        ``(runs, summary)`` DataFrames.
    """
    runs = runs_table(rows, factor_columns)
    runs.to_csv(out / 'runs.csv', index=False)
    runs.to_parquet(out / 'runs.parquet', index=False)
    summary = summary_table(runs, factor_columns)
    summary.to_csv(out / 'summary.csv', index=False)
    paired = paired_comparison(runs, factor_columns)
    if len(paired):
        paired.to_csv(out / 'paired.csv', index=False)
    figures = write_figures(runs, factor_columns, study.phase, out)
    commands = _write_failures(tasks, runs, out)
    trials = pd.DataFrame(list(trials))
    if len(trials):
        trials = trials.sort_values(['mode', 'cell', 'seed'], kind='stable')
        trials.to_csv(out / 'trials.csv', index=False)
    _write_report(study, runs, summary, paired, figures, commands, out, machine, trials)
    return runs, summary


def _write_failures(tasks, runs, out):
    failed = set(runs.loc[~runs['success'].astype(bool), 'run_id'])
    commands = []
    if not failed:
        return commands
    folder = out / FAILED_DIR
    folder.mkdir(exist_ok=True)
    for task in tasks:
        if task['run_id'] not in failed:
            continue
        path = folder / f'{task["run_id"]}.yaml'
        header = (f'# Run {task["run_id"]} of a study ({task["label"]}, seed {task["seed"]}); '
                  f'radio: loss {task["radio"]["loss"]}, delay {task["radio"]["delay_s"]} s, '
                  f'seed {task["radio"]["seed"]}.\n')
        path.write_text(header + yaml.safe_dump(task['scenario'], sort_keys=False),
                        encoding='utf-8')
        commands.append((task['run_id'], rerun_command(task, path.resolve(), out.resolve())))
    (out / RERUN_FILE).write_text(
        '# Each line reruns one failed run of the study alone (from the project root).\n'
        + ''.join(f'{command}\n' for _, command in commands), encoding='utf-8')
    return commands


def _fmt(value, digits=3):
    if value is None or (isinstance(value, float) and value != value):
        return '-'
    if isinstance(value, float):
        return f'{value:.{digits}g}'
    return str(value)


def _markdown(frame, columns):
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    for _, row in frame.iterrows():
        lines.append('| ' + ' | '.join(_fmt(row[c]) for c in columns) + ' |')
    return '\n'.join(lines)


def _trials_section(trials, summary):
    """The report's lines on the real trials: lockstep against the centralized runs,
    realtime success beside the simulated."""
    lines = ['## Real trials', '']
    labels = dict(zip(summary['cell'], summary['label']))
    lockstep = trials[trials['mode'] == 'lockstep']
    if len(lockstep):
        ran = lockstep[lockstep['error'].fillna('') == '']
        worst = pd.to_numeric(ran['difference_m']).max() if len(ran) else float('nan')
        lines.append(f'Lockstep (real processes, `--distributed`): {len(lockstep)} trials, '
                     f'{len(ran)} ran to their end; the largest position difference from '
                     f'their centralized runs is {_fmt(worst)} m'
                     + (' (equal to the centralized simulation).' if worst <= 1e-6 else '.'))
        lines.append('')
    live = trials[trials['mode'] == 'realtime']
    if len(live):
        lines += ['Realtime (`--live`): the live success rate beside the simulated one, per '
                  'cell (Wilson 95 %).', '', '| cell | live | simulated |', '|---|---|---|']
        for cell, group in live.groupby('cell', sort=True):
            k, n = int(group['success'].sum()), len(group)
            low, high = wilson_interval(k, n)
            row = summary[summary['cell'] == cell].iloc[0]
            lines.append(f'| {labels[cell]} | {k}/{n} [{low:.2f}, {high:.2f}] | '
                         f'{row["successes"]}/{row["runs"]} [{row["success_low"]:.2f}, '
                         f'{row["success_high"]:.2f}] |')
        lines.append('')
    failed = trials[trials['error'].fillna('') != '']
    if len(failed):
        lines.append(f'{len(failed)} trials did not run to their end (`trials.csv`, column '
                     '`error`).')
        lines.append('')
    return lines


def _rate(summary, name):
    return [f'{r:.3f} [{lo:.3f}, {hi:.3f}]' for r, lo, hi in zip(
        summary[f'{name}_rate'], summary[f'{name}_low'], summary[f'{name}_high'])]


def _median_iqr(summary, metric, digits=3):
    return [f'{m:.{digits}g} [{a:.{digits}g}, {b:.{digits}g}]' if m == m else '-' for m, a, b in
            zip(summary[f'{metric}_median'], summary[f'{metric}_q25'], summary[f'{metric}_q75'])]


def _agents_section(summary, success_error_m):
    """The report's table of the figures the multi-agent safety literature reports."""
    shown = summary.assign(
        agent_safe=_rate(summary, 'agent_safe'), agent_finish=_rate(summary, 'agent_finish'),
        agent_success=_rate(summary, 'agent_success'),
        deadlocks=[f'{r} ({a})' for r, a in zip(summary['deadlock_runs'],
                                                summary['deadlocked_agents'])],
        min_distance=[f'{m:.3g} ({med})' for m, med in zip(
            summary['min_pair_distance_m'], _median_iqr(summary, 'min_pair_distance_m'))],
        formation=[f'{t} (n={n})' for t, n in zip(_median_iqr(summary, 'time_to_formation_s'),
                                                  summary['time_to_formation_s_n'])],
        wall=_median_iqr(summary, 'wall_time_s', 2))
    return [
        '## Per agent: the figures of the multi-agent safety literature', '',
        f'Per agent, over every agent of every run of the cell: *safe* (never within '
        f'`a_ij` of anyone, and not the robot whose controller stopped the run on a '
        f'neighbour within it), *finish* (within {success_error_m:g} m of its slot at the '
        f'end of a run that did not diverge), *success* (both). The interval is the '
        f'Wilson 95 % interval at the effective sample size of agents grouped in runs '
        f'(`formation_studies.intervals.clustered_wilson_interval`: the agents of one '
        f'run are not independent). Deadlocks: runs with an agent at rest (|v| < '
        f'{REST_SPEED_MPS:g} m/s, |w| < {REST_YAW_RATE_RADPS:g} rad/s) outside its success '
        f'distance for {DEADLOCK_S:g} s or longer, and in brackets those agents. Smallest '
        f'distance between two agents [m]: the least of the cell, then the median [IQR] '
        f'of the runs. Time to formation [s]: from when every agent stays within the '
        f'success distance (median [IQR] over the runs that formed: n). Wall time [s] of '
        f'one run in a worker: median [IQR].', '',
        _markdown(shown, ['label', 'agent_safe', 'agent_finish', 'agent_success', 'deadlocks',
                          'min_distance', 'formation', 'wall']),
        '']


def _write_report(study, runs, summary, paired, figures, commands, out, machine, trials):
    wall = runs[list(WALL_COLUMNS)].sum().iloc[0]
    shown = summary.assign(
        success=[f'{k}/{n} = {r:.2f} [{lo:.2f}, {hi:.2f}]' for k, n, r, lo, hi in zip(
            summary['successes'], summary['runs'], summary['success_rate'],
            summary['success_low'], summary['success_high'])],
        min_clearance=[f'{m:.3g} [{a:.3g}, {b:.3g}]' if m == m else '-' for m, a, b in zip(
            summary['min_clearance_m_median'], summary['min_clearance_m_q25'],
            summary['min_clearance_m_q75'])],
        convergence=[f'{m:.3g} [{a:.3g}, {b:.3g}] (n={n})' if m == m else f'- (n={n})'
                     for m, a, b, n in zip(summary['convergence_time_s_median'],
                                           summary['convergence_time_s_q25'],
                                           summary['convergence_time_s_q75'],
                                           summary['convergence_time_s_n'])],
        effort=[f'{m:.3g}' if m == m else '-' for m in summary['control_effort_median']])
    text = [
        f'# Study {study.name}',
        '',
        f'Written {datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}'
        + (f' on {machine}' if machine else '') + '.',
        f'Study file `{study.path}`, base scenario `{study.scenario_path}`, '
        f'hash `{study.sha256[:16]}`.',
        f'{len(runs)} runs in {runs["cell"].nunique()} cells, seeds {study.first_seed} to '
        f'{study.first_seed + study.runs_per_cell - 1} in every cell (a seed draws the same '
        'start in every cell of the same robots, so the cells are compared on the same '
        f'starts); {wall:.0f} s of run time in the workers.',
        '',
        f'A run succeeds when it has no collision, does not diverge and ends with every '
        f'robot within {study.success_error_m:g} m of its slot. The interval is the Wilson '
        '95 % score interval of the success rate; clearance, convergence time [s] and '
        'control effort [N^2 m^2 s, mean over robots of the integral of the squared wheel '
        'torques] are medians with the interquartile range in brackets (convergence time '
        'over the runs that converged: n).',
        '',
        '## Per cell',
        '',
        _markdown(shown, ['label', 'success', 'collisions', 'divergences', 'converged',
                          'min_clearance', 'convergence', 'effort']),
        '',
        'All numbers: `summary.csv`; every run: `runs.csv`, `runs.parquet`.',
        '',
    ]
    if 'agent_safe_rate' in summary:
        text += _agents_section(summary, study.success_error_m)
    if len(paired):
        text += ['## Controllers on the same starts', '',
                 'Per setting of the other factors and pair of controllers: seeds where only '
                 'A succeeded, only B, and both (the discordant pairs are what a McNemar test '
                 'counts).', '',
                 _markdown(paired, [c for c in paired.columns]), '']
    if len(trials):
        text += _trials_section(trials, summary)
    text += ['## Figures', '']
    text += [f'![{name}]({name})' for name in figures]
    text += ['', '## Failed runs', '']
    if commands:
        text.append(f'{len(commands)} failed runs; each scenario is in `{FAILED_DIR}/`, and '
                    f'`{RERUN_FILE}` reruns each alone. The first:')
        text.append('')
        reasons = runs.set_index('run_id')
        for run_id, command in commands[:_SHOWN_FAILURES]:
            row = reasons.loc[run_id]
            why = ('diverged: ' + row['diverged_reason'] if row['diverged']
                   else 'collided' if row['collided'] else
                   f'final position error {_fmt(row["final_position_error_m"])} m')
            text.append(f'- `{run_id}` ({row["label"]}, seed {row["seed"]}): {why}  ')
            text.append(f'  `{command}`')
    else:
        text.append('None.')
    (out / 'report.md').write_text('\n'.join(text) + '\n', encoding='utf-8')
