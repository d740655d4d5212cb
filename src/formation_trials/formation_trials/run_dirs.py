"""Where a run writes: outputs of two runs never mix.

Without ``--out`` a run writes a fresh directory ``out/<scenario>/<UTC timestamp>``
and points ``out/<scenario>/latest`` at it. An explicit ``--out`` must be new or
empty; ``--force`` clears it only when it carries this project's run marker (a
``provenance.json`` a run wrote), never anything else. A run writes its
provenance first, with ``"finished": false``, and again with ``"finished": true``
at the end, so an interrupted run never looks complete.

This module imports neither rclpy nor message types.
"""

import datetime
import os
import shutil
from pathlib import Path

#: The run marker: the provenance record every run writes into its directory.
MARKER = 'provenance.json'


class RunDirError(ValueError):
    """An output directory a run may not write to; the message is one line."""


def add_run_dir_arguments(parser):
    """``--out`` and ``--force`` of a program that writes a run, on ``parser``."""
    parser.add_argument('--out', type=Path,
                        help='output directory, new or empty (default: a fresh '
                             'out/<scenario>/<UTC time> under the current directory, '
                             'with out/<scenario>/latest pointing at it)')
    parser.add_argument('--force', action='store_true',
                        help="replace the previous run's output in --out")


def prepare_run_dir(out, *, scenario_name, root, force=False, now=None):
    """The directory a run writes to, created and empty.

    Parameters
    ----------
    out : Path or None
        The ``--out`` given, or None for a fresh timestamped directory under
        ``root / scenario_name``, which ``root / scenario_name / 'latest'`` then
        points at.
    scenario_name : str
        Names the default directory.
    root : Path
        Where default directories go (the project's ``out/``).
    force : bool
        Clear an explicit ``out`` that holds a previous run's output.
    now : datetime.datetime, optional
        The instant that names a default directory (default: now, UTC).

    Raises
    ------
    RunDirError
        If ``out`` exists and is not a directory, is not empty (without ``force``),
        holds something that is not a run's output (with ``force``), or cannot be
        created or written.
    """
    if out is None:
        return _fresh_dir(Path(root) / scenario_name, now)
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise RunDirError(f'--out {out}: exists and is not a directory')
        if any(out.iterdir()):
            _clear(out, force)
    _make(out)
    return out


def _fresh_dir(parent, now):
    stamp = (now or datetime.datetime.now(datetime.timezone.utc)).strftime('%Y%m%dT%H%M%S.%fZ')
    out = parent / stamp
    _make(out)
    latest = parent / 'latest'
    # Replace the link atomically, so a reader never finds it missing.
    staging = parent / f'.latest-{os.getpid()}'
    try:
        if staging.is_symlink():
            staging.unlink()
        staging.symlink_to(stamp)
        os.replace(staging, latest)
    except OSError as err:
        raise RunDirError(f'{latest}: cannot point it at {stamp}: {err.strerror}') from None
    return out


def _clear(out, force):
    if not force:
        raise RunDirError(f'--out {out}: not empty (give a new directory, or --force to replace '
                          'the previous run written there)')
    if not (out / MARKER).is_file():
        raise RunDirError(f'--out {out}: not empty and not a run directory (no {MARKER}); '
                          '--force clears only the output of a run')
    for entry in out.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def _make(out):
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RunDirError(f'--out {out}: cannot create it: {err.strerror}') from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise RunDirError(f'--out {out}: not writable')
