"""The record codec (formation_common.records) and its decoders: a message larger than
its receiver's bound is refused before anything is decoded from it."""

import math
import time

import pytest

from attacks import oversized_record
from formation_common.records import (
    MAX_LABEL_CHARS, RecordError, pack_records, record_fields, unpack_records)
from formation_common.codecs import (
    BROADCAST_FIELDS, STATE_FIELDS, broadcasts_from_msg, internals_from_msg, loop_command,
    loop_internals_from_msg, reference_from_msg, states_from_msg)

FIELDS = ('t', 'id', 'x')


def test_records_within_the_bound_come_back_as_they_went():
    rows = [(0.5, 1.0, 2.0), (0.5, 3.0, -4.0)]
    assert unpack_records(pack_records(FIELDS, rows), FIELDS, max_rows=2) == rows
    assert unpack_records(pack_records(FIELDS, []), FIELDS, max_rows=0) == []


def test_more_records_than_the_bound_are_refused_before_they_are_decoded():
    msg = pack_records(FIELDS, [(0.5, n, 0.0) for n in range(3)])
    with pytest.raises(RecordError, match='3 records, more than the 2 expected'):
        unpack_records(msg, FIELDS, max_rows=2)
    # A layout that claims fewer records than the data holds: the data size decides.
    msg.layout.dim[0].size = 1
    with pytest.raises(RecordError, match='9 values, more than 2 records of 3 fields'):
        unpack_records(msg, FIELDS, max_rows=2)
    # Refused whatever the values: the NaN past the bound is never looked at.
    msg = pack_records(FIELDS, [(0.5, 1.0, 0.0), (0.5, 2.0, math.nan)])
    with pytest.raises(RecordError, match='more than the 1 expected'):
        unpack_records(msg, FIELDS, max_rows=1)


@pytest.mark.parametrize('decode, fields', [
    (lambda msg: states_from_msg(msg, 4), STATE_FIELDS),
    (lambda msg: broadcasts_from_msg(msg, 4), BROADCAST_FIELDS),
    (internals_from_msg, None), (reference_from_msg, None),
    (lambda msg: loop_command(msg, ('alpha_v',)), ('t', 'alpha_v')),
    (loop_internals_from_msg, ('t', 'tau_right', 'tau_left'))])
def test_every_decoder_refuses_a_million_values_at_once(decode, fields):
    msg = oversized_record(fields or BROADCAST_FIELDS)
    start = time.perf_counter()
    with pytest.raises(RecordError, match='refused undecoded|expected records'):
        decode(msg)
    # Refused without building a record: decoding the 55,555 broadcasts takes 0.5 s
    # here, the refusal 50 us.
    assert time.perf_counter() - start < 0.05


def test_a_label_beyond_the_longest_a_record_carries_is_refused_and_quoted_short():
    msg = pack_records(('t',), [(0.0,)])
    msg.layout.dim[1].label = 't,' + 'x' * MAX_LABEL_CHARS
    with pytest.raises(RecordError, match=r'more than the 4096 a record may carry') as err:
        record_fields(msg)
    assert len(str(err.value)) < 200
    with pytest.raises(RecordError, match='got layout') as err:
        unpack_records(msg, ('t',), max_rows=1)
    assert len(str(err.value)) < 200


def test_a_bundle_refused_for_its_size_names_the_bound():
    msg = pack_records(STATE_FIELDS, [(0.0, n, 0.0, 0.0, 0.0, 0.0, 0.0) for n in range(5)])
    assert len(states_from_msg(msg, 5)) == 5
    with pytest.raises(RecordError, match='5 records, more than the 4 expected'):
        states_from_msg(msg, 4)
