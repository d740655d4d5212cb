"""The codecs of the project's typed messages (formation_common.codecs): every value
comes back as it went, through the wire too; a decoder refuses a non-finite value,
and a relayed array longer than its receiver's bound before it decodes an entry."""

import math
import time

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from attacks import oversized_bundle
from formation_common import codecs, names
from formation_common.codecs import MessageError
from formation_common.values import ReferenceSample, RobotState, SharedTerms
from formation_loops.torque_loop import FormationTorqueLoop

SHARED = SharedTerms(3, (0.1, -0.2), (0.3, -0.4), 0.5, 0.6, 0.7, (0.8, -0.9))
STATE = RobotState(1.5, -2.5, 0.25, 0.75, -0.125)


def through_the_wire(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def test_a_reference_comes_back_exactly_with_named_fields():
    sample = ReferenceSample(*(0.1 * n + 1.0 / 3.0 for n in range(15)))
    msg = through_the_wire(codecs.reference_to_msg(sample))
    assert codecs.reference_from_msg(msg) == sample
    assert (msg.position.x, msg.velocity.y, msg.speed_mps) == (sample.x, sample.vy, sample.u)
    assert msg.header.frame_id == names.WORLD_FRAME


def test_a_broadcast_travels_as_itself_through_the_relay_bundle():
    cast = codecs.broadcast_msg(0.42, STATE, (7.0, -8.0), SHARED)
    assert (cast.state.id, cast.state.t_s, cast.x_ref_m) == (3, 0.42, 7.0)
    bundle = through_the_wire(codecs.neighbour_broadcasts_msg([cast]))
    ((t, state, reference, shared),) = codecs.broadcasts_from_msg(bundle, 1)
    assert (t, state, reference, shared) == (0.42, STATE, (7.0, -8.0), SHARED)
    assert codecs.broadcast_row(cast)[:2] == (0.42, 3)


def test_relayed_states_come_back_by_id():
    rows = [(0.2, 2, 1.0, 2.0, 0.5, 0.1, -0.1), (0.2, 4, -1.0, 0.0, 0.0, 0.0, 0.0)]
    msg = through_the_wire(codecs.neighbour_states_msg(rows))
    assert [(t, j, s) for t, j, s in codecs.states_from_msg(msg, 2)] == [
        (t, j, RobotState(*rest)) for t, j, *rest in rows]


def test_the_loop_command_and_internals_come_back_by_name():
    values = tuple(0.5 + n for n in range(len(FormationTorqueLoop.COMMAND_FIELDS)))
    msg = through_the_wire(codecs.loop_command_msg(1.25, FormationTorqueLoop.COMMAND_FIELDS,
                                                   values))
    assert codecs.loop_command(msg, FormationTorqueLoop.COMMAND_FIELDS) == (1.25, values)
    assert msg.kappa_x == values[FormationTorqueLoop.COMMAND_FIELDS.index('kappa_x')]
    internals = {**{f'theta_hat_{n}': 0.1 * n for n in range(6)}, 'estimate_restarts': 2.0}
    record = codecs.loop_internals_from_msg(through_the_wire(
        codecs.loop_internals_msg(1.25, 0.3, -0.4, internals)))
    assert record == {'t': 1.25, 'tau_right': 0.3, 'tau_left': -0.4, **internals}
    # Another loop's internals travel by name.
    other = codecs.loop_internals_from_msg(codecs.loop_internals_msg(
        0.0, 0.0, 0.0, {'integral_right': 0.5, 'integral_left': -0.5}))
    assert (other['integral_right'], other['integral_left']) == (0.5, -0.5)


def test_a_loop_that_takes_another_set_point_is_refused_by_name():
    msg = codecs.loop_command_msg(0.0, ('alpha_v',), (1.0,))
    with pytest.raises(MessageError, match="not 'v'"):
        codecs.loop_command(msg, ('v', 'w'))


def test_the_controller_internals_come_back_as_their_record():
    record = {name: 0.25 * n for n, name in enumerate(codecs.INTERNAL_FIELDS)}
    record.update(neighbours_heard=3.0, neighbours_remembered=1.0)
    msg = through_the_wire(codecs.internals_record_msg(record))
    assert codecs.internals_from_msg(msg) == record
    assert (msg.kappa_x, msg.neighbours_heard, list(msg.theta_hat)[0]) == (
        record['kappa_x'], 3, record['theta_hat_0'])


@pytest.mark.parametrize('decode, bad', [
    (codecs.reference_from_msg, lambda: _set(codecs.reference_to_msg(
        ReferenceSample(*([1.0] * 15))), 'jerk', 'x', math.nan)),
    (lambda msg: codecs.states_from_msg(msg, 4), lambda: codecs.neighbour_states_msg(
        [(0.0, 1, math.inf, 0.0, 0.0, 0.0, 0.0)])),
    (lambda msg: codecs.broadcasts_from_msg(msg, 4), lambda: codecs.neighbour_broadcasts_msg(
        [codecs.broadcast_msg(0.0, STATE, (math.nan, 0.0), SHARED)])),
    (lambda msg: codecs.loop_command(msg, FormationTorqueLoop.COMMAND_FIELDS),
     lambda: codecs.loop_command_msg(0.0, ('alpha_v',), (math.nan,))),
    (codecs.loop_internals_from_msg, lambda: codecs.loop_internals_msg(
        0.0, math.nan, 0.0, {}))])
def test_every_decoder_refuses_a_value_that_is_not_finite(decode, bad):
    with pytest.raises(MessageError, match='not finite'):
        decode(bad())


def _set(msg, field, component, value):
    setattr(getattr(msg, field), component, value)
    return msg


def test_a_reference_that_does_not_move_is_refused():
    with pytest.raises(MessageError, match='is not > 0'):
        codecs.reference_from_msg(codecs.reference_to_msg(ReferenceSample(*([0.0] * 15))))


def test_a_bundle_of_a_million_values_is_refused_before_any_entry_is_decoded():
    msg = oversized_bundle(fill=math.nan)
    start = time.perf_counter()
    with pytest.raises(MessageError, match='55555 entries, at most 4 expected'):
        codecs.broadcasts_from_msg(msg, 4)
    # The NaNs are never looked at: refused on the count (here: 4 us; decoding the
    # 55,555 broadcasts would take about a second).
    assert time.perf_counter() - start < 0.05
    states = codecs.neighbour_states_msg([(0.0, n, 0.0, 0.0, 0.0, 0.0, 0.0) for n in range(5)])
    assert len(codecs.states_from_msg(states, 5)) == 5
    with pytest.raises(MessageError, match='5 entries, at most 4 expected'):
        codecs.states_from_msg(states, 4)


def test_every_project_topic_names_a_type_that_is_installed():
    for topic in (names.REFERENCE, names.BROADCAST, names.NEIGHBOUR_STATES,
                  names.NEIGHBOUR_BROADCASTS, names.INTERNALS, names.LOOP_COMMAND,
                  names.LOOP_INTERNALS, names.MONITOR_STATE):
        cls = codecs.message_type(topic)
        assert f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}' == topic.type
        assert 'header' in cls.get_fields_and_field_types()
