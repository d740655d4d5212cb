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

Every receiver also says how many records a message may hold (``max_rows``: one for
a single record, the number of robots for a relayed bundle), and a message with more,
or with more values than that many records hold, is refused before a single record
is built from it: a stranger's array of a million values costs a comparison, not a
million tuples. A layout label longer than :data:`MAX_LABEL_CHARS` is refused as
well, and error messages quote at most :data:`QUOTED_CHARS` of one.
"""

import math

from std_msgs.msg import Float64MultiArray, MultiArrayDimension

#: The longest field label a record may carry (the project's widest, the
#: controller's internals, is 330 characters).
MAX_LABEL_CHARS = 4096
#: How much of a label an error message quotes.
QUOTED_CHARS = 80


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


def unpack_records(msg, fields, *, max_rows):
    """Return the records of ``msg`` as tuples of floats in the order of ``fields``.

    Parameters
    ----------
    msg : std_msgs.msg.Float64MultiArray
    fields : sequence of str
    max_rows : int
        The most records the message may hold; checked, with the data size, before
        anything is decoded.

    Raises
    ------
    RecordError
        If the message holds more than ``max_rows`` records or more values than
        they would, the layout does not name exactly ``fields``, the data size does
        not match it, or a value is NaN or infinite.
    """
    dims = msg.layout.dim
    width = len(fields)
    data = msg.data
    if len(dims) == 2 and dims[0].size > max_rows:
        raise RecordError(f'{dims[0].size} records, more than the {max_rows} expected '
                          '(refused undecoded)')
    if len(data) > max_rows * width:
        raise RecordError(f'{len(data)} values, more than {max_rows} records of {width} '
                          'fields hold (refused undecoded)')
    if len(dims) != 2 or dims[0].label != 'rows' or dims[1].label != ','.join(fields):
        got = ' x '.join(d.label for d in dims[:3]) or 'no layout'
        raise RecordError(f'expected records of ({",".join(fields)}), got layout '
                          f'{_quoted(got)}')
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
    """The field names a record message declares in its layout.

    Raises
    ------
    RecordError
        If it has no record layout, or a label longer than :data:`MAX_LABEL_CHARS`.
    """
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != 'rows':
        raise RecordError('not a record message (expected dims rows x fields)')
    label = dims[1].label
    if len(label) > MAX_LABEL_CHARS:
        raise RecordError(f'a field label of {len(label)} characters, more than the '
                          f'{MAX_LABEL_CHARS} a record may carry ({_quoted(label)})')
    return tuple(label.split(','))


def _quoted(text):
    """``text`` as an error message quotes it: at most :data:`QUOTED_CHARS` of it."""
    return text if len(text) <= QUOTED_CHARS else f'{text[:QUOTED_CHARS]}...'

