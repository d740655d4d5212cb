"""Message <-> value conversions of the reference generator: the reference sample
as a one-record message (the record layout of :mod:`formation_common.records`)."""

from formation_common.records import RecordError, pack_records, unpack_records
from reference_generator.trajectories import ReferenceSample

REFERENCE_FIELDS = tuple(ReferenceSample.__dataclass_fields__)


def reference_to_msg(sample):
    """One reference sample as a one-record message."""
    return pack_records(REFERENCE_FIELDS, [[getattr(sample, f) for f in REFERENCE_FIELDS]])


def reference_from_msg(msg):
    """The :class:`ReferenceSample` of a reference message.

    Raises
    ------
    RecordError
        If the message is not one finite reference record with ``u > 0``.
    """
    rows = unpack_records(msg, REFERENCE_FIELDS, max_rows=1)
    if len(rows) != 1:
        raise RecordError(f'a reference message holds one record, got {len(rows)}')
    sample = ReferenceSample(*rows[0])
    if not sample.u > 0.0:
        raise RecordError(f'reference speed u = {sample.u} is not > 0')
    return sample
