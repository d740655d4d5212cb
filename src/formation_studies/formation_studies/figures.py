"""Figures of a study (matplotlib, PNG): the success rate against each factor with its
Wilson interval, the per-agent safe, finish and success rates against each factor
with their clustered intervals, the distributions of min clearance, convergence time
and the smallest distance between two agents per cell, and a phase diagram of the
success rate over two factors."""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from formation_studies.summary import AGENT_RATES, agent_rates, rate_by  # noqa: E402

_DPI = 110


def write_figures(runs, factor_columns, phase, out):
    """Write every figure of the study into directory ``out``; returns their names."""
    names = []
    series = ['controller'] if 'controller' in factor_columns else []
    for factor in factor_columns:
        if factor == 'controller' and len(factor_columns) > 1:
            continue
        name = f'success_vs_{factor}.png'
        _success_against(runs, factor, [s for s in series if s != factor], out / name)
        names.append(name)
        if 'agents' in runs:
            name = f'agent_rates_vs_{factor}.png'
            _agent_rates_against(runs, factor, [s for s in series if s != factor], out / name)
            names.append(name)
    for metric, title in (('min_clearance_m', 'min clearance [m]'),
                          ('convergence_time_s', 'convergence time [s]'),
                          ('min_pair_distance_m', 'smallest distance between two agents [m]')):
        if metric not in runs:
            continue
        name = f'{metric}_by_cell.png'
        _distributions(runs, metric, title, out / name)
        names.append(name)
    if phase is not None:
        name = f'phase_{phase[0]}_x_{phase[1]}.png'
        _phase(runs, phase, series, out / name)
        names.append(name)
    return names


def _success_against(runs, factor, series, path):
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    groups = runs.groupby(series, sort=False) if series else [(('all runs',), runs)]
    values = sorted(runs[factor].unique(), key=_order)
    position = {value: k for k, value in enumerate(values)}
    shift = 0.08
    for s, (key, group) in enumerate(groups):
        rates = rate_by(group, [factor])
        x = np.array([position[v] for v in rates[factor]]) + shift * (s - (len(groups) - 1) / 2)
        y = rates['success_rate'].to_numpy()
        err = np.vstack([y - rates['success_low'], rates['success_high'] - y])
        label = key[0] if isinstance(key, tuple) else key
        ax.errorbar(x, y, yerr=err, marker='o', capsize=3, label=str(label))
    ax.set_xticks(range(len(values)), [str(v) for v in values])
    ax.set_xlabel(factor)
    ax.set_ylabel('success rate (Wilson 95 %)')
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _agent_rates_against(runs, factor, series, path):
    fig, axes = plt.subplots(1, len(AGENT_RATES), figsize=(4.0 * len(AGENT_RATES), 3.8),
                             squeeze=False)
    groups = list(runs.groupby(series, sort=False)) if series else [(('all runs',), runs)]
    values = sorted(runs[factor].unique(), key=_order)
    shift = 0.08
    for ax, (rate, _) in zip(axes[0], AGENT_RATES):
        for s, (key, group) in enumerate(groups):
            x, y, low, high = [], [], [], []
            for k, value in enumerate(values):
                figures = agent_rates(group[group[factor] == value])
                if not figures:
                    continue
                x.append(k + shift * (s - (len(groups) - 1) / 2))
                y.append(figures[f'{rate}_rate'])
                low.append(figures[f'{rate}_rate'] - figures[f'{rate}_low'])
                high.append(figures[f'{rate}_high'] - figures[f'{rate}_rate'])
            label = key[0] if isinstance(key, tuple) else key
            ax.errorbar(x, y, yerr=[low, high], marker='o', capsize=3, label=str(label))
        ax.set_xticks(range(len(values)), [str(v) for v in values])
        ax.set_xlabel(factor)
        ax.set_title(f'per-agent {rate.removeprefix("agent_")} rate', fontsize=9)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel('rate (clustered Wilson 95 %)')
    axes[0][-1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _distributions(runs, metric, title, path):
    cells = runs.groupby('cell', sort=True)
    data, labels = [], []
    for _, group in cells:
        values = group[metric].dropna().to_numpy(float)
        data.append(values if len(values) else np.array([np.nan]))
        labels.append(group['label'].iloc[0])
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(labels) + 2.0), 4.5))
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=70, ha='right', fontsize=7)
    ax.set_ylabel(title)
    if metric == 'min_clearance_m':
        ax.axhline(0.0, color='red', lw=0.8)
    ax.grid(alpha=0.3, axis='y')
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _phase(runs, axes, series, path):
    x_factor, y_factor = axes
    panels = list(runs.groupby(series, sort=False)) if series else [(('all runs',), runs)]
    xs = sorted(runs[x_factor].unique(), key=_order)
    ys = sorted(runs[y_factor].unique(), key=_order)
    fig, grid = plt.subplots(1, len(panels), figsize=(4.0 * len(panels) + 1.2, 3.6),
                             squeeze=False, layout='constrained')
    image = None
    for ax, (key, group) in zip(grid[0], panels):
        rates = rate_by(group, [y_factor, x_factor]).set_index([y_factor, x_factor])
        cells = np.full((len(ys), len(xs)), np.nan)
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                if (yv, xv) in rates.index:
                    cells[i, j] = rates.loc[(yv, xv), 'success_rate']
                    low, high = rates.loc[(yv, xv), ['success_low', 'success_high']]
                    ax.text(j, i, f'{cells[i, j]:.2f}\n[{low:.2f}, {high:.2f}]', ha='center',
                            va='center', fontsize=7)
        image = ax.imshow(cells, vmin=0.0, vmax=1.0, cmap='RdYlGn', origin='lower',
                          aspect='auto')
        ax.set_xticks(range(len(xs)), [str(v) for v in xs])
        ax.set_yticks(range(len(ys)), [str(v) for v in ys])
        ax.set_xlabel(x_factor)
        ax.set_ylabel(y_factor)
        ax.set_title(str(key[0] if isinstance(key, tuple) else key), fontsize=9)
    fig.colorbar(image, ax=grid[0].tolist(), label='success rate')
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _order(value):
    # Numbers by value, names by text, in one sort.
    return (0, float(value), '') if isinstance(value, (int, float, np.number)) else (1, 0.0, str(value))
