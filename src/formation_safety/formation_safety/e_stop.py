"""``e_stop on | off | release ID...``: engage or release the e-stop of a running
trial, or release the collision monitor's stop of some robots.

    e_stop on              True on /e_stop: every robot's dynamics node stops it
    e_stop off             False on /e_stop: the e-stop is released
    e_stop release 1 3     False on /robot_1/safety_stop and /robot_3/safety_stop

It runs in the trial's domain (``ROS_DOMAIN_ID``, printed by the runner on its first
line; ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` as the runner's trials use), waits
until the topic has a subscriber, publishes once, latched
(:data:`formation_common.qos.STOP_QOS`), and waits until every subscriber has
acknowledged it. The same from a full ROS install::

    ros2 topic pub --once --qos-reliability reliable --qos-durability transient_local \\
        /e_stop std_msgs/msg/Bool '{data: true}'

Exit status 0 once every subscriber has the message; 1 when no subscriber appeared,
or not every one acknowledged, within ``--timeout-s`` (the message is sent all the
same); 2 for bad arguments; 130 when interrupted while waiting (that message is not
sent).
"""

import argparse
import os
import sys
import time

import rclpy
from rclpy.duration import Duration
from std_msgs.msg import Bool

from formation_common import names
from formation_common.executor import init_with_stop_flag
from formation_common.qos import STOP_QOS
from formation_safety.conversions import stop_msg

EXIT_OK, EXIT_UNDELIVERED, EXIT_INTERRUPTED = 0, 1, 130
#: How long the matched subscribers must stay as many as the graph shows before the
#: message goes out [s]: discovery announces the participants of a trial over about
#: a second.
SETTLE_S = 1.0


def deliveries(command, robot_ids):
    """``[(topic, value)]`` that ``command`` (``on``, ``off``, ``release``) sends."""
    if command == 'release':
        return [(names.robot_topic(rid, names.SAFETY_STOP), False) for rid in robot_ids]
    return [(names.E_STOP.name, command == 'on')]


def _matched(node, publisher, topic, timeout_s, stop):
    """Wait until every subscriber of ``topic`` the graph shows is matched and that
    has held for :data:`SETTLE_S` (the dynamics nodes listen volatile: one matched
    after the message went out would not get it); return how many there are."""
    deadline = time.monotonic() + timeout_s
    settled_since, seen = None, -1
    while time.monotonic() < deadline and not stop:
        matched = publisher.get_subscription_count()
        if matched != seen or node.count_subscribers(topic) > matched:
            settled_since, seen = time.monotonic(), matched
        elif matched and time.monotonic() - settled_since >= SETTLE_S:
            break
        rclpy.spin_once(node, timeout_sec=0.1)
    return publisher.get_subscription_count()


def _robot_id(text):
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f'a robot id is an integer >= 0, got {text[:20]!r}')
    return value


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='e_stop', description=__doc__.splitlines()[0])
    parser.add_argument('command', choices=('on', 'off', 'release'))
    parser.add_argument('robots', nargs='*', type=_robot_id, metavar='ID',
                        help='release: the robots whose collision-monitor stop to release')
    parser.add_argument('--timeout-s', type=float, default=10.0,
                        help='wait this long for a subscriber and for its acknowledgement '
                             '(default 10)')
    args = parser.parse_args(argv)
    if (args.command == 'release') != bool(args.robots):
        parser.error('release takes the ids of the robots to release; on and off take none')
    stop = init_with_stop_flag()
    node = rclpy.create_node(f'e_stop_{os.getpid()}', start_parameter_services=False)
    status = EXIT_OK
    try:
        for topic, value in deliveries(args.command, args.robots):
            publisher = node.create_publisher(Bool, topic, STOP_QOS)
            subscribers = _matched(node, publisher, topic, args.timeout_s, stop)
            if stop:
                print(f'e_stop: interrupted before {topic} was sent', file=sys.stderr)
                return EXIT_INTERRUPTED
            publisher.publish(stop_msg(value))
            acked = publisher.wait_for_all_acked(Duration(seconds=args.timeout_s))
            if not subscribers or not acked:
                print(f'e_stop: {topic} {str(value).lower()} sent, but '
                      + ('nobody listens (is a trial running in ROS_DOMAIN_ID='
                         f'{os.environ.get("ROS_DOMAIN_ID", "0")}?)' if not subscribers else
                         f'not every one of its {subscribers} subscribers acknowledged it'),
                      file=sys.stderr)
                status = EXIT_UNDELIVERED
            else:
                print(f'e_stop: {topic} {str(value).lower()}: delivered to {subscribers} '
                      'subscriber(s)')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
