"""The record layout the project uses on its ``std_msgs/Float64MultiArray`` topics.

Custom ``.msg`` packages cannot be built against the PyPI wheels, so a stamped
record of named float64 fields travels as a ``Float64MultiArray`` with a
self-describing layout::

    layout.dim[0]: label 'rows',               size n, stride n * m
    layout.dim[1]: label 'field_1,field_2,...', size m, stride m
    data: the n x m values, row-major; the first field of every record is 't',
          the trial time [s] the record holds for

A receiver checks the labels against the fields it expects, so a layout change is
refused loudly instead of being misread. Float64 travels through CDR exactly.
"""

import math

from std_msgs.msg import Float64MultiArray, MultiArrayDimension


class RecordError(ValueError):
    """A record message whose layout, size or values are not what was expected."""


def pack_records(fields, rows):
    """Pack ``rows`` (sequences of floats, one per record) into a Float64MultiArray."""
    msg = Float64MultiArray()
    width = len(fields)
    msg.layout.dim = [
        MultiArrayDimension(label='rows', size=len(rows), stride=len(rows) * width),
        MultiArrayDimension(label=','.join(fields), size=width, stride=width),
    ]
    msg.data = [float(value) for row in rows for value in row]
    return msg


def unpack_records(msg, fields):
    """Return the records of ``msg`` as tuples of floats in the order of ``fields``.

    Raises
    ------
    RecordError
        If the layout does not name exactly ``fields``, the data size does not
        match it, or a value is NaN or infinite.
    """
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != 'rows' or dims[1].label != ','.join(fields):
        got = ' x '.join(d.label for d in dims) or 'no layout'
        raise RecordError(f'expected records of ({",".join(fields)}), got layout {got}')
    width = len(fields)
    data = msg.data
    if dims[1].size != width or len(data) != dims[0].size * width:
        raise RecordError(
            f'layout says {dims[0].size} records of {dims[1].size} fields, '
            f'data has {len(data)} values')
    rows = [tuple(data[n * width:(n + 1) * width]) for n in range(dims[0].size)]
    for row in rows:
        for name, value in zip(fields, row):
            if not math.isfinite(value):
                raise RecordError(f'field {name} is {value}')
    return rows


def record_fields(msg):
    """The field names a record message declares in its layout."""
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != 'rows':
        raise RecordError('not a record message (expected dims rows x fields)')
    return tuple(dims[1].label.split(','))
