"""Pictures of a whole trial beyond the time series of :mod:`~.plots`: formation
snapshots, the communication graph (who hears whom) at several instants, and an
animation of the run.

Who is within radio range is decided by :func:`formation_network.radio.hears` on the
true positions, the rule of the range relay and of the centralized simulation. When
the deliveries are known (a bag holds each robot's ``radio/neighbour_broadcasts``),
the links in range that the radio lost (loss, delay) are drawn apart from those that
delivered, and a delivery outside range (the relay decided on an earlier
position) is drawn as delivered. Figures
are drawn with :class:`matplotlib.figure.Figure` on the Agg canvas (no GUI backend)
and the animation is written by matplotlib's Pillow writer. Nothing here imports
rclpy or ROS message types.
"""

from pathlib import Path

import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from formation_network.radio import hears

from formation_lab.trace import Trace

#: Instants shown by the snapshot and communication-graph figures.
SNAPSHOTS = 6

#: Frames per second of the animation, and the most frames it holds: a long trial
#: is shown faster rather than made into a file of tens of megabytes.
FPS = 10
MAX_FRAMES = 200


def snapshot_indices(periods, count=SNAPSHOTS):
    """``count`` period indices spread evenly over ``periods``, first and last included."""
    return np.unique(np.linspace(0, periods - 1, count).round().astype(int))


def links(trace: Trace, comm_radius, k):
    """``[(j, i)]`` column pairs such that robot column i is in range of column j at
    period k."""
    n = len(trace.robot_ids)
    positions = [(trace.x[k, c], trace.y[k, c]) for c in range(n)]
    return [(j, i) for i in range(n) for j in range(n)
            if i != j and hears(positions[i], positions[j], comm_radius[i])]


def link_status(trace: Trace, comm_radius, k, heard=None):
    """``(delivered, lost)`` lists of ``(j, i)`` column pairs at period k.

    ``heard`` maps a period to ``{receiver id: ids heard}``; without it every link
    in range counts as delivered. With it, ``delivered`` holds the links robot i
    received a broadcast over at period k and ``lost`` the links in range that
    delivered nothing then.
    """
    in_range = links(trace, comm_radius, k)
    if heard is None:
        return in_range, []
    column = {rid: c for c, rid in enumerate(trace.robot_ids)}
    delivered = sorted((column[j], column[i]) for i, senders in heard.get(k, {}).items()
                       if i in column for j in senders if j in column and j != i)
    received = set(delivered)
    return delivered, [pair for pair in in_range if pair not in received]


def write_trial_figures(trace: Trace, comm_radius, out_dir, animation=True,
                        heard=None) -> list[Path]:
    """Write ``formation.png``, ``comm_graph.png`` and (``animation``) ``animation.gif``.

    Parameters
    ----------
    trace : Trace
        The trial, with at least one period.
    comm_radius : sequence of float
        Rc_i of each robot, in the order of ``trace.robot_ids`` [m].
    out_dir : str or Path
        Existing directory (files are overwritten).
    animation : bool
        Also write the animation (the slow part: about a second per 20 frames).
    heard : dict, optional
        The deliveries, ``{period: {receiver id: ids heard}}`` (see `link_status`).

    Returns
    -------
    list of Path
    """
    if len(trace.t) == 0:
        raise ValueError('the trace holds no recorded period')
    out_dir = Path(out_dir)
    written = []
    for name, figure in (('formation.png', _formation(trace)),
                         ('comm_graph.png', _comm_graph(trace, comm_radius, heard))):
        FigureCanvasAgg(figure).print_png(out_dir / name)
        written.append(out_dir / name)
    if animation:
        written.append(write_animation(trace, comm_radius, out_dir / 'animation.gif', heard))
    return written


def _extent(trace: Trace):
    margin = float(np.max(trace.safety_radius)) + 1.0
    xs = np.concatenate([trace.x.ravel(), trace.x_ref.ravel()])
    ys = np.concatenate([trace.y.ravel(), trace.y_ref.ravel()])
    finite_x, finite_y = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
    return (finite_x.min() - margin, finite_x.max() + margin,
            finite_y.min() - margin, finite_y.max() + margin)


def _draw_instant(axes, trace: Trace, k, extent, pairs=()):
    """Robots (safety circle, heading), their reference slots and the links ``pairs``
    at period k."""
    n = len(trace.robot_ids)
    if pairs:
        segments = [[(trace.x[k, j], trace.y[k, j]), (trace.x[k, i], trace.y[k, i])]
                    for j, i in pairs]
        axes.add_collection(LineCollection(segments, colors='0.55', linewidths=0.8, zorder=1))
    for c in range(n):
        color = f'C{c % 10}'
        x, y, yaw = trace.x[k, c], trace.y[k, c], trace.yaw[k, c]
        axes.add_patch(Circle((x, y), trace.safety_radius[c], fill=False, color=color, lw=1.2,
                              zorder=2))
        length = trace.safety_radius[c]
        axes.plot([x, x + length * np.cos(yaw)], [y, y + length * np.sin(yaw)], color=color,
                  lw=1.5, zorder=3)
        axes.plot(trace.x_ref[k, c], trace.y_ref[k, c], marker='x', color=color, ms=6, zorder=3)
        axes.annotate(str(trace.robot_ids[c]), (x, y), ha='center', va='center',
                      fontsize='small', zorder=4)
    axes.set_xlim(extent[0], extent[1])
    axes.set_ylim(extent[2], extent[3])
    _axes_style(axes)


def _axes_style(axes):
    axes.set_aspect('equal')
    axes.set_xlabel('x [m]')
    axes.set_ylabel('y [m]')
    axes.grid(True, alpha=0.3)


def _grid(count):
    columns = min(3, count)
    return -(-count // columns), columns


def _formation(trace: Trace) -> Figure:
    instants = snapshot_indices(len(trace.t))
    rows, columns = _grid(len(instants))
    figure = Figure(figsize=(4.2 * columns, 4.0 * rows), layout='constrained')
    grid = np.atleast_1d(figure.subplots(rows, columns, squeeze=False)).ravel()
    extent = _extent(trace)
    for axes, k in zip(grid, instants):
        _draw_instant(axes, trace, k, extent)
        axes.set_title(f't = {trace.t[k]:.3g} s', fontsize='medium')
    for axes in grid[len(instants):]:
        axes.set_visible(False)
    figure.suptitle('Formation snapshots: safety circles R_i, headings, slots q_id (x)')
    return figure


def _comm_graph(trace: Trace, comm_radius, heard) -> Figure:
    instants = snapshot_indices(len(trace.t))
    rows, columns = _grid(len(instants))
    figure = Figure(figsize=(4.2 * columns, 4.0 * rows), layout='constrained')
    grid = np.atleast_1d(figure.subplots(rows, columns, squeeze=False)).ravel()
    extent = _extent(trace)
    n = len(trace.robot_ids)
    for axes, k in zip(grid, instants):
        delivered, lost = link_status(trace, comm_radius, k, heard)
        for pairs, style in ((delivered, {'color': '0.4', 'ls': '-'}),
                             (lost, {'color': 'tab:red', 'ls': '--'})):
            for j, i in pairs:
                # An arrow j -> i: i hears j (the receiver's radius decides). Bent,
                # so that i -> j, lost or not, runs beside it rather than over it.
                axes.annotate('', xy=(trace.x[k, i], trace.y[k, i]),
                              xytext=(trace.x[k, j], trace.y[k, j]),
                              arrowprops={'arrowstyle': '->', 'lw': 1.0, 'shrinkA': 8,
                                          'shrinkB': 8, 'connectionstyle': 'arc3,rad=0.12',
                                          **style})
        for c in range(n):
            axes.plot(trace.x[k, c], trace.y[k, c], marker='o', ms=14, color=f'C{c % 10}',
                      ls='')
            axes.annotate(str(trace.robot_ids[c]), (trace.x[k, c], trace.y[k, c]), ha='center',
                          va='center', color='white', fontsize='small', weight='bold')
        axes.set_xlim(extent[0], extent[1])
        axes.set_ylim(extent[2], extent[3])
        _axes_style(axes)
        title = f't = {trace.t[k]:.3g} s: {len(delivered)} of {n * (n - 1)} links'
        if heard is not None:
            title += f', {len(lost)} in range not received'
        axes.set_title(title, fontsize='medium')
    for axes in grid[len(instants):]:
        axes.set_visible(False)
    if heard is None:
        figure.suptitle('Communication graph: an arrow j -> i where robot i is in range of '
                        'robot j (|q_i - q_j| <= Rc_i)')
    else:
        figure.suptitle('Communication graph: an arrow j -> i where robot i received robot '
                        "j's broadcast;\nred, dashed: in range (|q_i - q_j| <= Rc_i) but not "
                        'received (lost, or still delayed)')
    return figure


def write_animation(trace: Trace, comm_radius, path, heard=None) -> Path:
    """Write a GIF of the whole trial: robots, safety circles, links, slots.

    The links are those delivered when ``heard`` is given (see `link_status`), else
    those in range. At most :data:`MAX_FRAMES` frames at :data:`FPS`, evenly spread
    over the trial.
    """
    path = Path(path)
    frames = np.unique(np.linspace(0, len(trace.t) - 1, min(MAX_FRAMES, len(trace.t)))
                       .round().astype(int))
    figure = Figure(figsize=(6, 6), dpi=80, layout='constrained')
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    extent = _extent(trace)
    writer = PillowWriter(fps=FPS)
    with writer.saving(figure, str(path), dpi=80):
        for k in frames:
            axes.clear()
            _draw_instant(axes, trace, k, extent, link_status(trace, comm_radius, k, heard)[0])
            # The path so far, thinned to a few hundred points (colours C0, C1, ... as
            # the robots, since clear() restarts the colour cycle).
            stride = max(1, k // 400)
            axes.plot(trace.x[:k + 1:stride], trace.y[:k + 1:stride], lw=0.6, alpha=0.5)
            axes.set_title(f't = {trace.t[k]:6.2f} s   grey: links '
                           + ('in range' if heard is None else 'delivered'))
            writer.grab_frame()
    return path
