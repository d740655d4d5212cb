"""Two or more runs side by side: :class:`Run`, :func:`write_comparison`.

A run is the output directory of ``run``, ``simulate`` or ``analyze`` (its
``metrics.json``, ``samples.csv`` and ``scenario.yaml``): lockstep against realtime,
two gain settings, one commit against another. The comparison is
``comparison.png`` (largest tracking error and minimum clearance against time, and
the paths, one line style per run) and the table of their metrics as
``comparison.csv`` and ``comparison.md``. The command line is
:mod:`formation_trials.programs.compare`.
"""

import csv
import itertools
import json
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from formation_lab.samples import read_samples_csv
from formation_lab.scenario import ScenarioError, load_scenario

#: Rows of the table: (label, path into metrics.json).
ROWS = (
    ('mode', ('mode',)),
    ('duration [s]', ('duration_s',)),
    ('periods', ('periods',)),
    ('min clearance [m]', ('min_clearance_m',)),
    ('min clearance at [s]', ('min_clearance_t_s',)),
    ('collision samples', ('collisions',)),
    ('final position error [m]', ('final_position_error_m',)),
    ('final heading error [rad]', ('final_heading_error_rad',)),
    ('convergence time [s]', ('convergence_time_s',)),
    ('phi_II initial', ('lyapunov_initial',)),
    ('phi_II final', ('lyapunov_final',)),
    ('torque limit hits', ('torque_limit_hits',)),
    ('diverged', ('diverged',)),
    ('wall time [s]', ('timing', 'wall_time_s')),
    ('neighbour age p50 [s]', ('timing', 'neighbour_age_s', 'p50')),
    ('neighbour age p99 [s]', ('timing', 'neighbour_age_s', 'p99')),
)

_STYLES = ('-', '--', ':', '-.')


class RunError(Exception):
    """A directory that is not the output of a run."""


class Run:
    """One run's outputs: label, metrics, samples by robot, safety radii by robot.

    Raises
    ------
    RunError
        If ``directory`` lacks a readable ``metrics.json`` or ``samples.csv``.
    """

    def __init__(self, directory, label=None):
        directory = Path(directory)
        self.label = label or directory.name
        try:
            self.metrics = json.loads((directory / 'metrics.json').read_text(encoding='utf-8'))
            self.samples = read_samples_csv(directory / 'samples.csv')
        except (OSError, ValueError, KeyError) as err:
            raise RunError(f'{directory}: not the output of a run: {err}') from None
        provenance = directory / 'provenance.json'
        try:
            self.metrics.setdefault('mode', json.loads(provenance.read_text())['mode'])
        except (OSError, ValueError, KeyError):
            self.metrics.setdefault('mode', None)
        try:
            scenario = load_scenario(directory / 'scenario.yaml')
            self.radius = {spec.id: spec.safety_radius for spec in scenario.robots}
        except (OSError, ScenarioError):
            self.radius = None
        if not self.samples:
            raise RunError(f'{directory}: samples.csv holds no row')

    def tracking_error(self):
        """``(t, largest |q_i - q_id| over the robots)`` at the sampled instants."""
        ids = sorted(self.samples)
        t = self.samples[ids[0]]['t']
        rows = min(len(self.samples[i]['t']) for i in ids)
        errors = [np.hypot(self.samples[i]['x'][:rows] - self.samples[i]['x_ref'][:rows],
                           self.samples[i]['y'][:rows] - self.samples[i]['y_ref'][:rows])
                  for i in ids]
        return t[:rows], np.max(errors, axis=0)

    def clearance(self):
        """``(t, min over pairs of |q_i - q_j| - R_i - R_j)``; None without radii or a pair."""
        ids = sorted(self.samples)
        if self.radius is None or len(ids) < 2:
            return None
        rows = min(len(self.samples[i]['t']) for i in ids)
        gaps = [np.hypot(self.samples[i]['x'][:rows] - self.samples[j]['x'][:rows],
                         self.samples[i]['y'][:rows] - self.samples[j]['y'][:rows])
                - self.radius[i] - self.radius[j] for i, j in itertools.combinations(ids, 2)]
        return self.samples[ids[0]]['t'][:rows], np.min(gaps, axis=0)


def metric(metrics, path):
    """The value at ``path`` in nested ``metrics``, or None."""
    value = metrics
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def _cell(value):
    if value is None:
        return '-'
    if isinstance(value, float):
        return f'{value:.4g}'
    if isinstance(value, dict):
        return f'robot {value.get("robot")} at {value.get("t_s")} s'
    return str(value)


def table(runs):
    """``[[label, value per run ...]]`` of :data:`ROWS`, as text cells."""
    return [[label, *(_cell(metric(run.metrics, path)) for run in runs)] for label, path in ROWS]


def comparison_figure(runs):
    """The figure of ``comparison.png``."""
    figure = Figure(figsize=(13, 10), layout='constrained')
    top = figure.subfigures(2, 1, height_ratios=(1, 1.3))
    error_axes, clearance_axes = top[0].subplots(1, 2)
    paths_axes = top[1].add_subplot()
    for n, run in enumerate(runs):
        color = f'C{n % 10}'
        t, error = run.tracking_error()
        error_axes.plot(t, error, color=color, lw=1.2, label=run.label)
        gaps = run.clearance()
        if gaps is not None:
            clearance_axes.plot(*gaps, color=color, lw=1.2, label=run.label)
        style = _STYLES[n % len(_STYLES)]
        for m, rid in enumerate(sorted(run.samples)):
            samples = run.samples[rid]
            paths_axes.plot(samples['x'], samples['y'], color=f'C{m % 10}', ls=style, lw=1.0)
    error_axes.set_yscale('log', nonpositive='mask')
    error_axes.set(xlabel='time [s]', ylabel='max_i |q_i - q_id| [m]',
                   title='Largest tracking error')
    clearance_axes.axhline(0.0, color='k', lw=1.0)
    clearance_axes.set(xlabel='time [s]', ylabel='min_ij |q_i - q_j| - R_i - R_j [m]',
                       title='Minimum pairwise clearance')
    for axes in (error_axes, clearance_axes):
        axes.grid(True, alpha=0.4)
        axes.legend(fontsize='small')
    paths_axes.set_aspect('equal', adjustable='datalim')
    paths_axes.set(xlabel='x [m]', ylabel='y [m]', title='Paths (colour: robot, line style: run)')
    paths_axes.grid(True, alpha=0.4)
    paths_axes.legend(handles=[Line2D([], [], color='k', ls=_STYLES[n % len(_STYLES)],
                                      label=run.label) for n, run in enumerate(runs)],
                      fontsize='small')
    return figure


def write_comparison(runs, out_dir):
    """Write ``comparison.png``, ``comparison.csv`` and ``comparison.md``; return the
    markdown table."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(comparison_figure(runs)).print_png(out_dir / 'comparison.png')
    rows = table(runs)
    header = ['metric', *(run.label for run in runs)]
    with open(out_dir / 'comparison.csv', 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(header)
        writer.writerows(rows)
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(row) + ' |' for row in rows]
    text = '\n'.join(lines) + '\n'
    (out_dir / 'comparison.md').write_text(text, encoding='utf-8')
    return text
