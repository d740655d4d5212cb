"""``replay BAG [--rate R] [--topics T ...] [--loop]``: publishes a recorded bag again.

Every message goes out as it was recorded (the CDR bytes, not re-encoded), on its
topic with the QoS its publishers offered, at its recorded time: message n is
published ``(t_n - t_0) / rate`` wall seconds after the first. A lockstep trial's
bag holds ``/clock``, which is replayed like any topic, so nodes and tools with
``use_sim_time`` see the trial's own time; ``/trial/scenario`` and
``/trial/provenance`` are replayed too (transient local), so the analysis or a
marker node started later still gets them. RViz, Foxglove or any subscriber sees
a past trial as if it were live. ``--loop`` starts the bag again after its last
message until interrupted (as ``ros2 bag play --loop``; a lockstep bag's ``/clock``
then jumps back to the trial's start each time). Exit status 0 at the end of the
bag, or when a looping replay is interrupted; 130 when a single play is
interrupted; 2 with one line for a bag that cannot be read.
"""

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node

from formation_trials.bag import BagError, bag_contents, offered_qos, read_messages
from formation_trials.qos_matching import UnknownType, message_class, publisher_qos
from formation_common.executor import init_with_stop_flag

EXIT_OK, EXIT_INPUT, EXIT_INTERRUPTED = 0, 2, 130


class Replay:
    """Publishers for a bag's topics and the pacing of its messages.

    Parameters
    ----------
    node : rclpy.node.Node
    path : Path
        The bag.
    topics : collection of str, optional
        Only these topics (default: all).
    rate : float
        Speed factor: 2 plays twice as fast.

    Raises
    ------
    BagError
        For a bag that cannot be read, or one that holds none of ``topics``.
    """

    def __init__(self, node, path, topics=None, rate=1.0):
        if not rate > 0.0:
            raise BagError(f'rate must be > 0, got {rate}')
        contents = bag_contents(path)
        qos = offered_qos(path)
        wanted = {t: kind for t, (kind, count) in contents.topics.items()
                  if count and (topics is None or t in topics)}
        if not wanted:
            raise BagError(f'{path}: no messages on {sorted(topics) if topics else "any topic"}')
        self.path = path
        self.rate = rate
        self.publishers = {}
        self.skipped = []
        for topic, kind in sorted(wanted.items()):
            try:
                cls = message_class(kind)
            except UnknownType as err:
                self.skipped.append(f'{topic}: {err}')
                continue
            self.publishers[topic] = node.create_publisher(cls, topic, publisher_qos(qos[topic]))
        self.published = 0

    def run(self, stop, start_delay_s=1.0, loop=False):
        """Publish every message at its time; ``stop()`` true ends it early.

        ``start_delay_s`` gives subscribers a moment to match the new publishers
        before the first message. With ``loop`` the bag is played again from its
        first message until ``stop()``. Returns whether the last pass was played
        to its end (never, with ``loop``).
        """
        time.sleep(start_delay_s)
        while self._play_once(stop) and loop:
            pass
        return not loop and not stop()

    def _play_once(self, stop):
        first = None
        start = time.monotonic()
        for topic, _, stamp, data in read_messages(self.path, set(self.publishers)):
            if first is None:
                first = stamp
            due = start + (stamp - first) * 1e-9 / self.rate
            while not stop():
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                time.sleep(min(wait, 0.1))
            if stop():
                return False
            self.publishers[topic].publish(data)
            self.published += 1
        return True


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='replay', description='Publish a recorded bag again '
                                     'with its recorded timing.')
    parser.add_argument('bag', type=Path, help='bag directory or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    parser.add_argument('--start-delay-s', type=float, default=1.0,
                        help='wait before the first message, for subscribers to match (default 1)')
    parser.add_argument('--linger-s', type=float, default=1.0,
                        help='keep the publishers after the last message (default 1)')
    parser.add_argument('--loop', action='store_true',
                        help='play the bag again and again until interrupted')
    args = parser.parse_args(argv)
    stop = init_with_stop_flag()
    node = Node('trial_replay')
    try:
        try:
            replay = Replay(node, args.bag, set(args.topics) if args.topics else None, args.rate)
        except BagError as err:
            print(f'replay: {err}', file=sys.stderr)
            return EXIT_INPUT
        for line in replay.skipped:
            print(f'replay: not replayed: {line}', file=sys.stderr)
        print(f'replay: {len(replay.publishers)} topics from {args.bag} at rate {args.rate:g}',
              file=sys.stderr)
        try:
            finished = replay.run(lambda: bool(stop), args.start_delay_s, args.loop)
        except BagError as err:
            print(f'replay: {err}', file=sys.stderr)
            return EXIT_INPUT
        if finished:
            # Reliable delivery of the last messages needs the publishers alive a moment.
            end = time.monotonic() + args.linger_s
            while not stop and time.monotonic() < end:
                time.sleep(0.05)
        print(f'replay: {replay.published} messages published', file=sys.stderr)
        return EXIT_OK if finished or args.loop else EXIT_INTERRUPTED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
