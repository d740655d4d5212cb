"""The project's messages on the wire: prints figures, asserts nothing.

For a robot of a four-robot trial that hears its three neighbours: the serialized
size (CDR, what DDS carries and a bag stores) of each message it sends or takes, and
what a node pays for one: to encode it (the codec, formation_common.codecs, and rclpy's
serialization) and to decode it (rclpy's deserialization and the codec),
microseconds per message (the median of repeated runs).
"""

import argparse
import statistics
import time

from rclpy.serialization import deserialize_message, serialize_message

from formation_common import codecs, names
from formation_common.values import ReferenceSample, RobotState, SharedTerms
from formation_loops.torque_loop import FormationTorqueLoop

NEIGHBOURS = 3
STATE = RobotState(1.5, -2.5, 0.25, 0.75, -0.125)
SHARED = SharedTerms(2, (0.1, -0.2), (0.3, -0.4), 0.5, 0.6, 0.7, (0.8, -0.9))
COMMAND = FormationTorqueLoop.COMMAND_FIELDS
LOOP = {**{f'theta_hat_{n}': 0.1 * n for n in range(6)}, 'estimate_restarts': 0.0}


def cases():
    """``{topic: (encode, decode)}``, each a function of nothing."""
    sample = ReferenceSample(*(0.1 * n + 0.05 for n in range(15)))
    rows = [(0.2, j, 1.0, 2.0, 0.5, 0.1, -0.1) for j in range(2, 2 + NEIGHBOURS)]
    casts = [codecs.broadcast_msg(0.2, STATE, (7.0, -8.0), SHARED)] * NEIGHBOURS
    record = {name: 0.25 * n for n, name in enumerate(codecs.INTERNAL_FIELDS)}
    built = {
        names.REFERENCE.name: (lambda: codecs.reference_to_msg(sample), codecs.reference_from_msg),
        names.BROADCAST.name: (lambda: codecs.broadcast_msg(0.2, STATE, (7.0, -8.0), SHARED),
                            codecs.broadcast_row),
        names.NEIGHBOUR_STATES.name: (lambda: codecs.neighbour_states_msg(rows),
                                   lambda msg: codecs.states_from_msg(msg, NEIGHBOURS)),
        names.NEIGHBOUR_BROADCASTS.name: (lambda: codecs.neighbour_broadcasts_msg(casts),
                                       lambda msg: codecs.broadcasts_from_msg(msg, NEIGHBOURS)),
        names.INTERNALS.name: (lambda: codecs.internals_record_msg(record), codecs.internals_from_msg),
        names.LOOP_COMMAND.name: (lambda: codecs.loop_command_msg(0.2, COMMAND, range(len(COMMAND))),
                               lambda msg: codecs.loop_command(msg, COMMAND)),
        names.LOOP_INTERNALS.name: (lambda: codecs.loop_internals_msg(0.2, 0.1, -0.1, LOOP),
                                 codecs.loop_internals_from_msg),
    }
    return built


def per_call_us(function, argument, repeats):
    """Median over 5 rounds of the time [us] of one call of ``function(argument)``."""
    rounds = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            function(argument) if argument is not None else function()
        rounds.append((time.perf_counter() - start) / repeats * 1e6)
    return statistics.median(rounds)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=2000, help='calls per round')
    args = parser.parse_args()
    print(f'{"topic":<28} {"bytes":>6} {"encode [us]":>12} {"decode [us]":>12}')
    for topic, (encode, decode) in cases().items():
        data = serialize_message(encode())
        cls = type(encode())
        sent = per_call_us(lambda: serialize_message(encode()), None, args.repeats)
        taken = per_call_us(lambda raw: decode(deserialize_message(raw, cls)), data, args.repeats)
        print(f'{topic:<28} {len(data):>6} {sent:>12.1f} {taken:>12.1f}')


if __name__ == '__main__':
    main()
