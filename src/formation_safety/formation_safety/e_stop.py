"""``e_stop on | off | release ID...``: engage or release the e-stop of a running
trial, or release the collision monitor's stop of some robots.

    e_stop on              True on /e_stop: every robot's dynamics node stops it
    e_stop off             False on /e_stop: the e-stop is released
    e_stop release 1 3     False on /robot_1/safety_stop and /robot_3/safety_stop

It runs in the trial's domain (``ROS_DOMAIN_ID``, printed by the runner on its first
line; ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` as the runner's trials use), waits
until the topic has a subscriber, publishes (latched:
:data:`formation_common.qos.STOP_QOS`), publishes again whenever more subscribers
match, until none has for :data:`HOLD_S`, and waits until every one has
acknowledged it. Send one command at a time: while one repeats, another's message
may be followed by a repeat of the first. Much the same from a full ROS install (a
few repeats, since a subscriber that matches late gets only what comes after)::

    ros2 topic pub --times 10 --rate 2 --qos-reliability reliable \\
        --qos-durability transient_local /e_stop std_msgs/msg/Bool '{data: true}'

Exit status 0 once every subscriber has the message; 1 when no subscriber appeared,
or not every one acknowledged, within ``--timeout-s``; 2 for bad arguments; 130 when
interrupted (it says whether the message went out).
"""

import argparse
import os
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Bool

from formation_common import names
from formation_common.executor import init_with_stop_flag
from formation_common.qos import STOP_QOS
from formation_common.codecs import stop_msg

EXIT_OK, EXIT_UNDELIVERED, EXIT_INTERRUPTED = 0, 1, 130
#: After the first subscriber has matched, the message goes out again each time more
#: have, until none has for this long [s]. The tool is a new participant, and meeting
#: a whole trial takes seconds on a loaded machine (one that missed the first
#: announcements hears the next about 3 s later); the dynamics nodes listen to
#: ``/e_stop`` volatile, so one that matched after the message would not get it.
HOLD_S = 3.0


def deliveries(command, robot_ids, robots=names.RobotNames()):
    """``[(topic, value)]`` that ``command`` (``on``, ``off``, ``release``) sends; the
    robots' topics in the namespaces of ``robots``."""
    if command == 'release':
        return [(robots.topic(rid, names.SAFETY_STOP), False) for rid in robot_ids]
    return [(names.E_STOP.name, command == 'on')]


def _deliver(node, publisher, msg, timeout_s, stop):
    """Publish ``msg`` once a subscriber has matched and again whenever more have,
    until the count has held for :data:`HOLD_S` (for ``timeout_s`` at most); return how
    many subscribers it went to (0: nobody listened)."""
    deadline = time.monotonic() + timeout_s
    sent_to, since = 0, None
    while not stop and time.monotonic() < deadline:
        matched = publisher.get_subscription_count()
        if matched > sent_to:
            publisher.publish(msg)
            sent_to, since = matched, time.monotonic()
        elif sent_to and time.monotonic() - since >= HOLD_S:
            break
        rclpy.spin_once(node, timeout_sec=0.1)
    return sent_to


def _robot_id(text):
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f'a robot id is an integer >= 0, got {text[:20]!r}')
    return value


def main(args=None):
    """Command-line entry point; ``args`` as ``sys.argv`` (ROS arguments, such as an
    SROS2 ``--ros-args --enclave /formation/e_stop``, after the tool's own)."""
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog='e_stop', description=__doc__.splitlines()[0])
    parser.add_argument('command', choices=('on', 'off', 'release'))
    parser.add_argument('robots', nargs='*', type=_robot_id, metavar='ID',
                        help='release: the robots whose collision-monitor stop to release')
    parser.add_argument('--timeout-s', type=float, default=10.0,
                        help='wait this long for the subscribers and for their '
                             'acknowledgements (default 10)')
    parser.add_argument('--robot-namespace', default=names.ROBOT_NAMESPACE_FORMAT,
                        help="release: the robots' namespaces, {id} the robot's id "
                             '(default %(default)s)')
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    if (opts.command == 'release') != bool(opts.robots):
        parser.error('release takes the ids of the robots to release; on and off take none')
    refused = names.namespace_format_refusal(opts.robot_namespace)
    if refused:
        parser.error(refused)
    stop = init_with_stop_flag(argv)
    node = rclpy.create_node(f'e_stop_{os.getpid()}', start_parameter_services=False)
    status = EXIT_OK
    try:
        for topic, value in deliveries(opts.command, opts.robots,
                                       names.RobotNames(opts.robot_namespace)):
            publisher = node.create_publisher(Bool, topic, STOP_QOS)
            subscribers = _deliver(node, publisher, stop_msg(value), opts.timeout_s, stop)
            if stop:
                print(f'e_stop: interrupted ({topic} {"sent" if subscribers else "not sent"})',
                      file=sys.stderr)
                return EXIT_INTERRUPTED
            said = f'{topic} {str(value).lower()}'
            if not subscribers:
                print(f'e_stop: {said} not sent: nobody listens within {opts.timeout_s:g} s (is '
                      'a trial running in ROS_DOMAIN_ID='
                      f'{os.environ.get("ROS_DOMAIN_ID", "0")}?)', file=sys.stderr)
                status = EXIT_UNDELIVERED
            elif not publisher.wait_for_all_acked(Duration(seconds=opts.timeout_s)):
                print(f'e_stop: {said} sent, but not every one of its {subscribers} '
                      'subscribers acknowledged it', file=sys.stderr)
                status = EXIT_UNDELIVERED
            else:
                print(f'e_stop: {said}: delivered to {subscribers} subscriber(s)')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
