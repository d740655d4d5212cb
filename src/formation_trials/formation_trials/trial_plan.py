"""What a trial of a scenario needs of the ROS graph before it starts
(:func:`expected_endpoints`, waited for by :func:`wait_for_endpoints`), and what the
runner warns of before it starts one (:func:`realization_warning`)."""

import math
import time

from formation_common import names


def expected_endpoints(scenario, mode, recorded=False, monitor=False, plants='sim'):
    """``(topic, publishers, subscribers)`` every trial needs before it may start;
    ``recorded``: the recorder subscribes to each of them too; ``monitor``: the
    collision monitor watches every odometry and publishes every robot's stop, to
    which the robot's dynamics node (or robot side) and the monitor itself (it hears
    releases there) subscribe. ``plants`` ``'external'``: each robot's plant
    publishes its odometry, which its robot side (and the monitor) takes and
    republishes on ``formation/odom`` for the rest (and the recorder), and subscribes
    to the efforts its robot side publishes."""
    external = plants == 'external'
    lockstep = mode == 'lockstep'
    out = [(names.REFERENCE.name, 1, len(scenario.robots) + 1)]
    if lockstep:
        out.append((names.CLOCK.name, 1, len(scenario.robots) + 1))
    else:
        # The controllers, the relay, the loops beside the motors and the runner.
        n = len(scenario.robots)
        out.append((names.TRIAL_START.name, 1, n * (1 + scenario.torque_loop.at_robot) + 2))
    safety = ((names.SAFETY_STOP, 2),) if monitor else ()
    unrecorded = []
    for spec in scenario.robots:
        out += [(scenario.robot_names.topic(spec.id, topic), 1, subscribers) for topic, subscribers in (
            (names.formation_odometry(plants), 3 + lockstep + monitor * (not external)),
            *_command_endpoints(scenario, spec),
            (names.BROADCAST, 1), (names.NEIGHBOUR_STATES, 1), (names.NEIGHBOUR_BROADCASTS, 1),
            (names.INTERNALS, 1), *safety)]
        if external:
            # The plant's: its robot side and the monitor (the bag holds formation/odom).
            unrecorded += [(scenario.robot_names.topic(spec.id, topic), 1, subscribers)
                           for topic, subscribers in ((names.ODOM, 1 + monitor),
                                                      (names.EFFORT_COMMANDS, 1))]
    return [(topic, pubs, subs + recorded) for topic, pubs, subs in out] + unrecorded


def _command_endpoints(scenario, spec):
    """``(topic, subscribers)`` of what a robot's controller commands it with; with
    the torque loop at the robot, the runner also hears the loop's internals."""
    if scenario.torque_loop.at_robot:
        return (names.LOOP_COMMAND, 1), (names.LOOP_INTERNALS, 1)
    return ((names.CMD_VEL if spec.output == 'velocity' else names.CMD_WHEEL_TORQUE, 1),)


def realization_warning(scenario, mode):
    """Why ``scenario`` is unsafe to run in ``mode`` as it is realized, or None.

    Realtime, the single-rate law (torque loop at the controller) holds each torque
    for a period computed from a state and from neighbours that are up to a period
    or two old: with the paper's gains it diverged in 6 of 7 live runs of a
    5-robot case (issue 11). Without prediction, neighbours 20-100 ms old are used
    as they were.
    """
    if mode != 'realtime':
        return None
    if not scenario.torque_loop.at_robot:
        return ('realtime with the single-rate law (torque_loop at: controller): each '
                'torque is held a whole period and computed from a state and neighbours '
                'that are already old; set torque_loop {at: robot} and '
                'neighbour_prediction: true for the realtime-safe realization')
    if not scenario.neighbour_prediction:
        return ('realtime without neighbour_prediction: neighbours 20-100 ms old are used '
                'as they were')
    return None


def wait_for_endpoints(node, executor, needed, timeout, check):
    """Spin ``executor`` until ``node`` sees every ``(topic, publishers, subscribers)``
    of ``needed``, calling ``check()`` between spins (then :func:`wait_for_matching`:
    seen is not yet matched). Returns None, or what is still short after ``timeout``
    [s] (one line)."""
    def short():
        return [(topic, pubs, subs) for topic, pubs, subs in needed
                if node.count_publishers(topic) < pubs or node.count_subscribers(topic) < subs]
    if spin_until(executor, timeout, check, lambda: not short()):
        return None
    return ', '.join(f'{t} ({node.count_publishers(t)}/{p} pub, '
                     f'{node.count_subscribers(t)}/{s} sub)' for t, p, s in short()) or None


class MatchingReports:
    """What each node says on ``/diagnostics`` of the publishers its inputs matched
    (:data:`formation_common.names.MATCHED_INPUTS_KEY`): :meth:`take` each
    ``DiagnosticArray``; :attr:`matched` maps a node's name to ``{topic: count}``."""

    def __init__(self):
        self.matched = {}

    def take(self, msg):
        for status in msg.status:
            for item in status.values:
                if item.key == names.MATCHED_INPUTS_KEY:
                    self.matched[status.name] = dict(
                        (topic, int(count)) for topic, _, count in
                        (entry.rpartition('=') for entry in item.value.split()))


def unmatched(reports, node, nodes):
    """``{node name: what it lacks}`` of ``node`` (the runner) itself and of the
    ``nodes`` whose inputs have not matched every publisher ``node`` sees on their
    topics, or that said nothing."""
    own = {}
    for sub in node.subscriptions:
        own[sub.topic_name] = min(own.get(sub.topic_name, math.inf), sub.get_publisher_count())
    short = {}
    if lacking := _lacking(own, node):
        short[node.get_fully_qualified_name()] = lacking
    for fqn in nodes:
        matched = reports.matched.get(fqn)
        if matched is None:
            short[fqn] = 'not heard'
        elif lacking := _lacking(matched, node):
            short[fqn] = lacking
    return short


def _lacking(matched, node):
    """What of ``{topic: matched publishers}`` is short of the publishers ``node``
    sees: ``'topic matched/seen, ...'``, empty when nothing is."""
    seen = {topic: node.count_publishers(topic) for topic in matched}
    return ', '.join(f'{topic} {count}/{seen[topic]}' for topic, count in matched.items()
                     if count < seen[topic])


def wait_for_matching(reports, node, executor, nodes, timeout, check):
    """Spin ``executor`` until each of ``nodes`` (fully qualified names) said, on
    ``/diagnostics`` (:class:`MatchingReports` ``reports``), that each of its inputs
    matched every publisher ``node`` sees on its topic, calling ``check()`` between
    spins: a node's own view of the graph can lag the runner's, and a reliable message
    sent before its subscription matched may be lost. Returns None, or what is still
    unmatched after ``timeout`` [s] (one line)."""
    if spin_until(executor, timeout, check, lambda: not unmatched(reports, node, nodes)):
        return None
    short = unmatched(reports, node, nodes)
    return '; '.join(f'{fqn}: {value}' for fqn, value in sorted(short.items())) or None


#: Realtime: how long [s] the runner lets the machine settle between the inputs'
#: matching and the activation. The processes' start-up work (the first messages'
#: type supports, the discovery of the endpoints nobody waits for: /rosout, parameter
#: and lifecycle services) goes on for a while after the inputs matched, and a trial
#: activated at once ran its first seconds on a machine still busy with it. Through
#: an external plant at the paper's gains, whose 200 Hz loop has little delay margin
#: (docs/real_robot.md), swap4 diverged at t = 0.5-2.3 s in 7 of 7 runs started at
#: once, 3 of 7 with 3 s of settling (2026-12-24, this 2-core VM). Lockstep trials
#: need none: their time waits for every node.
REALTIME_SETTLE_S = 3.0


def spin_until(executor, timeout, check, done):
    """Spin ``executor`` until ``done()`` or for ``timeout`` [s], calling ``check()``
    between spins; whether ``done()`` came true."""
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            return False
        check()
        executor.spin_once(timeout_sec=0.1)
    return True
