"""``samples.csv``, the common ground for comparing runs (centralized against
distributed, one commit against another): written to round-trip exactly, read back
grouped by robot. Plain csv and numpy: the runner, the studies and the analysis
share it.
"""

import csv

import numpy as np

from formation_lab.metrics import SAMPLE_COLUMNS, sample_rows
from formation_lab.trace import Trace


def write_samples_csv(trace: Trace, path) -> None:
    """Write ``samples.csv``: one row per robot per sampled period.

    Columns are :data:`~.metrics.SAMPLE_COLUMNS` (``t,id,x,y,yaw,v,w,x_ref,y_ref``), SI
    units, yaw wrapped to (-pi, pi]. Floats are written with ``repr``, the shortest
    text that reads back as the same double, so the file round-trips exactly.

    Parameters
    ----------
    trace : Trace
        The trial; sampled as :func:`~.metrics.sample_indices` says.
    path : str or Path
        File to write (overwritten).

    Raises
    ------
    ValueError
        If a sampled value is not finite.
    """
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(SAMPLE_COLUMNS)
        for row in sample_rows(trace):
            writer.writerow([repr(row[name]) for name in SAMPLE_COLUMNS])


def read_samples_csv(path) -> dict[int, dict[str, np.ndarray]]:
    """Read a ``samples.csv`` back, grouped by robot.

    Parameters
    ----------
    path : str or Path
        File written by :func:`write_samples_csv`.

    Returns
    -------
    dict
        ``{robot_id: {column: ndarray}}`` for every column but ``id``, rows in file
        order (ascending time).

    Raises
    ------
    ValueError
        If the header is not exactly the expected one.
    """
    with open(path, newline='', encoding='utf-8') as stream:
        reader = csv.reader(stream)
        header = tuple(next(reader, ()))
        if header != SAMPLE_COLUMNS:
            raise ValueError(f'{path}: header {",".join(header)!r} is not '
                             f'{",".join(SAMPLE_COLUMNS)!r}')
        columns = {}
        for line in reader:
            values = dict(zip(header, line))
            robot = columns.setdefault(int(values['id']), {name: [] for name in header if name != 'id'})
            for name, column in robot.items():
                column.append(float(values[name]))
    return {robot_id: {name: np.array(column, dtype=float) for name, column in robot.items()}
            for robot_id, robot in columns.items()}
