"""Files a trial leaves behind: ``samples.csv`` (:mod:`formation_lab.samples`),
``metrics.json``, ``provenance.json`` and the plots, and the lines the runner says of
its progress and its result. Nothing here imports rclpy or ROS message types.
"""

import datetime
import importlib.metadata
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from formation_lab.metrics import compute_metrics
from formation_lab.samples import write_samples_csv
from formation_lab.simulation import progress_figures
from formation_trials.plots import write_plots

#: Where git is asked for the project commit: the checkout this module lives in.
_SOURCE_DIR = Path(__file__).resolve().parent

_PROJECT_PACKAGES = ('formation_loops', 'formation_common', 'formation_safety',
                     'reference_generator', 'formation_robot', 'formation_controller',
                     'robot_sim_node', 'formation_network', 'formation_lab', 'formation_tools',
                     'formation_trials')
# rclpy is looked up by both names: the ros-jazzy-rclpy wheel is what the venv pins,
# while the rclpy metadata it ships carries the upstream package.xml version.
_DEPENDENCIES = ('numpy', 'matplotlib', 'PyYAML', 'rclpy', 'ros-jazzy-rclpy')


def write_metrics_json(metrics: dict, path) -> None:
    """Write ``metrics.json`` (indent 2, sorted keys, NaN refused).

    Parameters
    ----------
    metrics : dict
        As returned by :func:`~.metrics.compute_metrics`.
    path : str or Path
        File to write (overwritten).

    Raises
    ------
    ValueError
        If a value is NaN or infinite: the outputs must never carry one.
    """
    _write_json(metrics, path)


def write_provenance(path, *, command_line, mode: str, extra: dict | None = None) -> dict:
    """Write ``provenance.json``: what produced a result, where and when.

    Parameters
    ----------
    path : str or Path
        File to write (overwritten).
    command_line : str or sequence of str
        The command that was run (e.g. ``sys.argv``); a sequence is recorded
        shell-quoted so it can be pasted back into a shell.
    mode : str
        How the trial was run, e.g. ``'centralized'`` or ``'distributed'``.
    extra : dict, optional
        More entries (scenario name, seed, ...), merged at the top level; they win
        over the standard ones of the same name.

    Returns
    -------
    dict
        What was written. Keys: ``commit`` (git HEAD of this checkout, or None),
        ``dirty`` (uncommitted changes, or None outside git), ``packages`` and
        ``versions`` (distribution name to version, None when not installed),
        ``python``, ``machine`` (``node``, ``platform``, ``cpu_count``),
        ``timestamp_utc`` (ISO 8601), ``command_line``, ``mode``, then ``extra``.
    """
    record = provenance_record(command_line=command_line, mode=mode, extra=extra)
    _write_json(record, path)
    return record


def provenance_record(*, command_line, mode: str, extra: dict | None = None) -> dict:
    """The content of ``provenance.json`` (see :func:`write_provenance`), not written."""
    if not isinstance(command_line, str):
        command_line = shlex.join(str(word) for word in command_line)
    commit, dirty = _git_state(_SOURCE_DIR)
    record = {
        'commit': commit,
        'dirty': dirty,
        'packages': {name: _version(name) for name in _PROJECT_PACKAGES},
        'versions': {name: _version(name) for name in _DEPENDENCIES},
        'python': sys.version,
        'machine': {
            'node': platform.node(),
            'platform': platform.platform(),
            'cpu_count': os.cpu_count(),
        },
        'timestamp_utc': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'command_line': command_line,
        'mode': mode,
    }
    record.update(extra or {})
    return record


def _write_json(content: dict, path) -> None:
    text = json.dumps(content, indent=2, sort_keys=True, allow_nan=False)
    Path(path).write_text(text + '\n', encoding='utf-8')


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def _git_state(directory: Path) -> tuple[str | None, bool | None]:
    """HEAD commit and dirty flag of the git checkout holding ``directory``."""
    def git(*args):
        return subprocess.run(['git', *args], cwd=directory, capture_output=True,
                              text=True, timeout=10, check=True).stdout

    try:
        commit = git('rev-parse', 'HEAD').strip()
        dirty = bool(git('status', '--porcelain').strip())
    except (OSError, subprocess.SubprocessError):
        # No git, or not a checkout (an installed copy, an unpacked archive).
        return None, None
    return commit, dirty


def trial_metrics(trace, extra_metrics=None):
    """The content of ``metrics.json``: :func:`~.metrics.compute_metrics` of ``trace``
    and ``extra_metrics`` (timing, ...)."""
    return {**compute_metrics(trace), **(extra_metrics or {})}


def write_trial_outputs(trace, metrics, scenario_path, out_dir, *, command_line, mode,
                        extra=None):
    """Write every output file of a trial to ``out_dir``: ``metrics`` (from
    :func:`trial_metrics`, computed first so that the exit status that goes into
    ``extra`` can depend on them) to metrics.json, ``extra`` into provenance.json.
    A trial that ended before its first sample (``trace`` None) has neither samples
    nor plots."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_metrics_json(metrics, out_dir / 'metrics.json')
    if trace is not None:
        write_samples_csv(trace, out_dir / 'samples.csv')
    shutil.copyfile(scenario_path, out_dir / 'scenario.yaml')
    write_provenance(out_dir / 'provenance.json', command_line=command_line, mode=mode,
                     extra=extra)
    if trace is not None:
        write_plots(trace, out_dir)


def progress_line(log, k, wall):
    """The runner's progress line at period ``k`` of a
    :class:`~formation_trials.periods.PeriodLog`, ``wall`` [s] into the trial."""
    ref = log.reference[k]
    specs = log.scenario.robots
    states = [log.odom[k][s.id] for s in specs]
    clearance, error = progress_figures(
        [st[0] for st in states], [st[1] for st in states],
        [ref.x + s.offset[0] for s in specs], [ref.y + s.offset[1] for s in specs],
        [s.safety_radius for s in specs])
    t = k * log.period
    return (f't = {t:7.1f} s   min clearance {clearance:7.3f} m   max tracking error '
            f'{error:7.3f} m   ({t / max(wall, 1e-9):.2f} trial s per wall s)')


def summary_line(trace, metrics, wall):
    """The runner's line of a trial's result (``metrics`` of ``trace``)."""
    return (f'{trace.t[-1]:.1f} s of trial in {wall:.1f} s wall; min clearance '
            f'{_fmt(metrics["min_clearance_m"], "m")}, final position error '
            f'{_fmt(metrics["final_position_error_m"], "m")}, convergence time '
            f'{_fmt(metrics["convergence_time_s"], "s")}')


def _fmt(value, unit):
    return 'none' if value is None else f'{value:.3f} {unit}'

