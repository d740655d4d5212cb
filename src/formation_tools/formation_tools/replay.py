"""A recorded bag published again: :class:`Replay`.

Every message goes out as it was recorded (the CDR bytes, not re-encoded), on its
topic with the QoS its publishers offered, at its recorded time: message n is
published ``(t_n - t_0) / rate`` wall seconds after the first. A lockstep trial's
bag holds ``/clock``, which is replayed like any topic, so nodes and tools with
``use_sim_time`` see the trial's own time; ``/trial/scenario`` and
``/trial/provenance`` are replayed too (transient local), so the analysis or a
marker node started later still gets them. RViz, Foxglove or any subscriber sees
a past trial as if it were live. Looping starts the bag again after its last
message until stopped (as ``ros2 bag play --loop``; a lockstep bag's ``/clock``
then jumps back to the trial's start each time). The command line is
:mod:`formation_tools.programs.replay`.
"""

import time

from formation_tools.bag import BagError, bag_contents, offered_qos, read_messages
from formation_tools.qos_matching import UnknownType, message_class, publisher_qos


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
        first = start = None
        for topic, _, stamp, data in read_messages(self.path, set(self.publishers)):
            if first is None:
                # From the first message at hand: opening the bag may take a while.
                first, start = stamp, time.monotonic()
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
