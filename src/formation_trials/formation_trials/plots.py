"""PNG plots of one trial, drawn from its :class:`~.trace.Trace` alone.

Figures are built with :class:`matplotlib.figure.Figure` and the Agg canvas rather
than pyplot, so no GUI backend is ever chosen, no window can open, and nothing is
left in pyplot's registry of open figures. Nothing here imports rclpy or ROS
message types.
"""

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from formation_lab.metrics import (
    CONVERGENCE_THRESHOLD_M, convergence_time, heading_errors, pairwise_clearance,
    position_errors)
from formation_lab.trace import Trace

#: Points per line above which time series are thinned for plotting.
MAX_POINTS = 2000

#: Labels of the Theta entries, eq. (36).
THETA_LABELS = ('b c', 'd11 (Dbar_11)', 'm11+m12', 'c/b', 'd22 (Dbar_22)', 'm11-m12')

#: Intermediate instants (besides start and end) at which paths.png draws safety circles.
_CIRCLE_INSTANTS = 3


def write_plots(trace: Trace, out_dir) -> list[Path]:
    """Write the plots of a trial as PNGs.

    Files: ``paths.png``, ``errors.png``, ``clearance.png``, ``lyapunov.png``,
    ``parameters.png``, ``torques.png``.

    Parameters
    ----------
    trace : Trace
        The trial, with at least one recorded period.
    out_dir : str or Path
        Existing directory to write into (files are overwritten).

    Returns
    -------
    list of Path
        The files written, in the order above.
    """
    if len(trace.t) == 0:
        raise ValueError('the trace holds no recorded period')
    out_dir = Path(out_dir)
    drawers = {
        'paths.png': _paths,
        'errors.png': _errors,
        'clearance.png': _clearance,
        'lyapunov.png': _lyapunov,
        'parameters.png': _parameters,
        'torques.png': _torques,
    }
    written = []
    for name, draw in drawers.items():
        figure = draw(trace)
        path = out_dir / name
        FigureCanvasAgg(figure).print_png(path)
        written.append(path)
    return written


def _thin(periods: int) -> np.ndarray:
    """Period indices to plot: evenly strided, always keeping the last one."""
    stride = max(1, -(-periods // MAX_POINTS))
    indices = np.arange(0, periods, stride)
    if indices[-1] != periods - 1:
        indices = np.append(indices, periods - 1)
    return indices


def _color(n: int):
    return f'C{n % 10}'


def _finish(axes, xlabel: str, ylabel: str, title: str | None = None) -> None:
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    if title:
        axes.set_title(title)
    axes.grid(True, which='major', alpha=0.4)


def _robot_legend(figure, trace: Trace, extra_handles=()) -> None:
    """One legend entry per robot id (colours are shared by all plots)."""
    handles = [Line2D([], [], color=_color(n), label=f'robot {robot_id}')
               for n, robot_id in enumerate(trace.robot_ids)]
    handles.extend(extra_handles)
    figure.legend(handles=handles, loc='outside right upper', fontsize='small')


def _paths(trace: Trace) -> Figure:
    figure = Figure(figsize=(9, 7.5), layout='constrained')
    axes = figure.add_subplot()
    keep = _thin(len(trace.t))
    last = len(trace.t) - 1
    instants = np.unique(np.linspace(0, last, _CIRCLE_INSTANTS + 2).round().astype(int))
    for n in range(len(trace.robot_ids)):
        color = _color(n)
        axes.plot(trace.x_ref[keep, n], trace.y_ref[keep, n], color=color, lw=1.0, ls='--', alpha=0.7)
        axes.plot(trace.x[keep, n], trace.y[keep, n], color=color, lw=1.5)
        for k in instants:
            # Start and end are the circles that matter; the others show the crossing.
            solid = k in (0, last)
            axes.add_patch(Circle((trace.x[k, n], trace.y[k, n]), trace.safety_radius[n],
                                  fill=False, color=color, lw=1.2 if solid else 0.7,
                                  ls='-' if solid else ':'))
        axes.plot(trace.x[0, n], trace.y[0, n], marker='o', color=color, ms=6)
        axes.plot(trace.x[last, n], trace.y[last, n], marker='s', color=color, ms=6, mfc='white')
    axes.set_aspect('equal', adjustable='datalim')
    times = ', '.join(f'{trace.t[k]:.3g}' for k in instants)
    _finish(axes, 'x [m]', 'y [m]', f'Paths and references (safety circles at t = {times} s)')
    style = [
        Line2D([], [], color='k', lw=1.5, label='path'),
        Line2D([], [], color='k', lw=1.0, ls='--', label='reference q_id'),
        Line2D([], [], color='k', ls='', marker='o', label='start'),
        Line2D([], [], color='k', ls='', marker='s', mfc='white', label='end'),
        Line2D([], [], color='k', lw=0.7, ls=':', label='safety circle R_i'),
    ]
    _robot_legend(figure, trace, style)
    return figure


def _errors(trace: Trace) -> Figure:
    figure = Figure(figsize=(10, 7), layout='constrained')
    top, bottom = figure.subplots(2, 1, sharex=True)
    keep = _thin(len(trace.t))
    t = trace.t[keep]
    position = position_errors(trace)[keep]
    heading = heading_errors(trace)[keep]
    for n in range(len(trace.robot_ids)):
        top.plot(t, position[:, n], color=_color(n), lw=1.0)
        bottom.plot(t, heading[:, n], color=_color(n), lw=1.0)
    top.axhline(CONVERGENCE_THRESHOLD_M, color='k', ls='--', lw=1.0)
    extra = [Line2D([], [], color='k', ls='--', lw=1.0,
                    label=f'convergence threshold {CONVERGENCE_THRESHOLD_M:g} m')]
    converged = convergence_time(trace.t, position_errors(trace), CONVERGENCE_THRESHOLD_M)
    if converged is not None:
        for axes in (top, bottom):
            axes.axvline(converged, color='k', ls=':', lw=1.0)
        extra.append(Line2D([], [], color='k', ls=':', lw=1.0, label=f'converged at {converged:.3g} s'))
    # Exact zeros (a robot on its reference) are dropped rather than breaking the log axis.
    top.set_yscale('log', nonpositive='mask')
    bottom.set_yscale('log', nonpositive='mask')
    _finish(top, '', '|q_i - q_id| [m]', 'Position error')
    _finish(bottom, 'time [s]', '|wrap(yaw_i - phi_od)| [rad]', 'Heading error')
    _robot_legend(figure, trace, extra)
    return figure


def _clearance(trace: Trace) -> Figure:
    figure = Figure(figsize=(10, 5), layout='constrained')
    axes = figure.add_subplot()
    _finish(axes, 'time [s]', 'min_ij |q_i - q_j| - R_i - R_j [m]', 'Minimum pairwise clearance')
    if len(trace.robot_ids) < 2:
        axes.text(0.5, 0.5, 'one robot: no pair', transform=axes.transAxes, ha='center', va='center')
        return figure
    pairs, by_pair = pairwise_clearance(trace)
    clearance = by_pair.min(axis=1)
    # Thin by the minimum over each block, not by striding, so no close pass is skipped.
    keep = _thin(len(trace.t))
    blocks = np.minimum.reduceat(clearance, keep)
    axes.plot(trace.t[keep], blocks, color='C0', lw=1.2, label='minimum clearance')
    axes.axhline(0.0, color='k', lw=1.0)
    bottom = min(np.nanmin(clearance), 0.0)
    top = max(np.nanmax(clearance), 0.0)
    margin = 0.05 * (top - bottom) or 1.0
    axes.axhspan(bottom - margin, 0.0, color='red', alpha=0.12, label='collision (clearance <= 0)')
    axes.set_ylim(bottom - margin, top + margin)
    k = int(np.nanargmin(clearance))
    first, second = pairs[int(np.nanargmin(by_pair[k]))]
    axes.plot(trace.t[k], clearance[k], marker='v', color='red', ls='',
              label=f'minimum {clearance[k]:.3g} m, robots {first} and {second}, t = {trace.t[k]:.3g} s')
    axes.legend(loc='best', fontsize='small')
    return figure


def _lyapunov(trace: Trace) -> Figure:
    figure = Figure(figsize=(10, 5), layout='constrained')
    axes = figure.add_subplot()
    title = 'Lyapunov function phi_II, eq. (37)'
    if not trace.lyapunov_applies:
        title += '\n(indicative only: d11 != d22 on some robot, the decrease is not guaranteed)'
    _finish(axes, 'time [s]', 'phi_II [-]', title)
    values = trace.lyapunov
    finite = np.isfinite(values)
    if not finite.any():
        axes.text(0.5, 0.5, 'not available', transform=axes.transAxes, ha='center', va='center')
        return figure
    keep = _thin(len(trace.t))
    axes.plot(trace.t[keep], values[keep], color='C0', lw=1.2)
    if np.all(values[finite] > 0.0):
        axes.set_yscale('log')
    return figure


def _parameters(trace: Trace) -> Figure:
    figure = Figure(figsize=(13, 7), layout='constrained')
    grid = figure.subplots(2, 3, sharex=True)
    keep = _thin(len(trace.t))
    t = trace.t[keep]
    for entry, axes in enumerate(grid.flat):
        for n in range(len(trace.robot_ids)):
            axes.plot(t, trace.theta_hat[keep, n, entry], color=_color(n), lw=1.0)
            axes.axhline(trace.theta_true[n, entry], color=_color(n), lw=1.0, ls='--', alpha=0.8)
        # Each Theta entry has its own unit, as eq. (36) groups the physical constants.
        _finish(axes, 'time [s]' if entry >= 3 else '', 'value [SI]', THETA_LABELS[entry])
    figure.suptitle('Parameter estimates Theta_hat_i (solid) and true Theta_i (dashed)')
    true_value = Line2D([], [], color='k', ls='--', lw=1.0, label='true value')
    _robot_legend(figure, trace, [true_value])
    return figure


def _torques(trace: Trace) -> Figure:
    figure = Figure(figsize=(10, 7), layout='constrained')
    grid = figure.subplots(2, 1, sharex=True)
    # Not thinned: the velocity loop acts within a few periods, and striding would
    # skip its torque spikes (Agg draws 15000-point lines fast enough).
    for wheel, (axes, name) in enumerate(zip(grid, ('right', 'left'))):
        for n in range(len(trace.robot_ids)):
            axes.plot(trace.t, trace.torque[:, n, wheel], color=_color(n), lw=1.0)
        _finish(axes, 'time [s]' if wheel == 1 else '', 'torque [N m]', f'{name.capitalize()} wheel torque (commanded, before any limit)')
    _robot_legend(figure, trace)
    return figure
