"""Formation offsets generated from a shape and a spacing, for the ``robots`` factor."""

import math


def formation_offsets(shape, spacing, count):
    """Offsets l_i [m] of ``count`` robots, centred on the reference point.

    Parameters
    ----------
    shape : {'ring', 'line', 'grid'}
        ``ring``: evenly on a circle, neighbours ``spacing`` apart; ``line``: along y;
        ``grid``: rows of ``ceil(sqrt(count))``, filled row by row.
    spacing : float
        Distance between adjacent slots [m].
    count : int
        Number of robots, at least 1.

    Returns
    -------
    list of (float, float)
        One offset per robot, robot ``k + 1`` taking entry ``k``.
    """
    if count < 1:
        raise ValueError(f'a formation needs at least one robot, got {count}')
    if shape == 'ring':
        if count == 1:
            return [(0.0, 0.0)]
        radius = spacing / (2.0 * math.sin(math.pi / count))
        # Start a quarter turn off the axis so the ring of four is the shipped square.
        return [(radius * math.cos(math.pi / 4 + 2 * math.pi * k / count),
                 radius * math.sin(math.pi / 4 + 2 * math.pi * k / count)) for k in range(count)]
    if shape == 'line':
        return [(0.0, (k - (count - 1) / 2.0) * spacing) for k in range(count)]
    if shape == 'grid':
        columns = math.ceil(math.sqrt(count))
        rows = math.ceil(count / columns)
        return [((k % columns - (columns - 1) / 2.0) * spacing,
                 (k // columns - (rows - 1) / 2.0) * spacing) for k in range(count)]
    raise ValueError(f'unknown formation shape {shape!r}')
