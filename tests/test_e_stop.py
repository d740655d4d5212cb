"""The e-stop tool (formation_safety.e_stop): it reaches every subscriber, also one
that matches late, releases the monitor's stop of the robots named, and says so
when nobody listens."""

import subprocess
import sys
import time

from std_msgs.msg import Bool

from formation_common import names
from formation_common.qos import E_STOP_LISTEN_QOS, STOP_QOS
from formation_safety.e_stop import deliveries
from trial_checks import spin_until


def tool(*args, env=None, timeout=60):
    return subprocess.run([sys.executable, '-m', 'formation_safety.e_stop', *args], env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)


def test_each_command_sends_its_value_on_its_topics():
    assert deliveries('on', []) == [('/e_stop', True)]
    assert deliveries('off', []) == [('/e_stop', False)]
    assert deliveries('release', [1, 3]) == [('/robot_1/safety_stop', False),
                                             ('/robot_3/safety_stop', False)]


def test_the_tool_reaches_every_subscriber_and_releases_the_robots_named(ros_node):
    """A volatile /e_stop subscriber (as the dynamics nodes listen) created while the
    tool already runs still gets the e-stop; release sends False on each robot's stop."""
    node, executor = ros_node
    heard = []
    node.create_subscription(Bool, names.E_STOP.name, lambda msg: heard.append(msg.data),
                             E_STOP_LISTEN_QOS)
    running = subprocess.Popen([sys.executable, '-m', 'formation_safety.e_stop', 'on'],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert spin_until(executor, lambda: heard, 30)
    late = []
    node.create_subscription(Bool, names.E_STOP.name, lambda msg: late.append(msg.data),
                             E_STOP_LISTEN_QOS)
    out, err = running.communicate(timeout=60)
    spin_until(executor, lambda: late, 5)
    assert running.returncode == 0, err
    assert heard[0] is True and late == [True]
    assert '/e_stop true: delivered to 2 subscriber(s)' in out
    released = {}
    for rid in (2, 5):
        node.create_subscription(Bool, names.robot_topic(rid, names.SAFETY_STOP),
                                 lambda msg, rid=rid: released.setdefault(rid, msg.data),
                                 STOP_QOS)
    done = tool('release', '2', '5')
    assert done.returncode == 0, done.stderr
    assert spin_until(executor, lambda: len(released) == 2, 10) and released == {2: False, 5: False}


def test_the_tool_says_when_nobody_listens(ros_domain):
    start = time.monotonic()
    done = tool('on', '--timeout-s', '2')
    assert done.returncode == 1
    assert 'nobody listens' in done.stderr and f'ROS_DOMAIN_ID={ros_domain}' in done.stderr
    assert time.monotonic() - start < 30


def test_the_tool_refuses_bad_arguments():
    for args in (['release'], ['on', '3'], ['release', 'x']):
        done = tool(*args)
        assert done.returncode == 2 and 'e_stop: error' in done.stderr, args
