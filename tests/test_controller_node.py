"""The controller node in one process, driven by a deterministic harness: its
callbacks are handed the messages a trial sends, its publishers record what it
sends. The node only converts: what it publishes is what its runtime, fed the same
events directly, returns; and a stop and a recovery (two log severities in a row)
leave it running."""

import dataclasses

import pytest

from formation_common import codecs
from formation_controller.node import FormationControllerNode
from formation_controller.law import SharedTerms
from formation_controller.runtime import Broadcast, Internals, WheelCommand
from formation_lab.scenario import load_scenario
from trial_checks import ROOT, harnessed_node, runtimes, start_state, state_after_configure

CONTROLLER = '/robot_1/formation_controller'


@pytest.fixture
def swap4():
    return load_scenario(ROOT / 'scenarios' / 'swap4.yaml')


@pytest.fixture
def node(swap4):
    """Robot 1's controller, lockstep, configured and active, its publishes recorded."""
    with harnessed_node(FormationControllerNode, swap4, CONTROLLER) as controller:
        yield controller


def feed_period(node, swap4, k, heard):
    """Period ``k`` of robot 1 as the relay and the others send it: its odometry, the
    reference, the relayed states ``heard`` (``[(id, RobotState)]``), no broadcasts."""
    t = k * 0.01
    own = start_state(swap4.robots[0])
    node._on_odom(codecs.odometry(t, '/robot_1', own.x, own.y, own.phi, own.v, own.w))
    node._on_reference(codecs.reference_to_msg(swap4.reference.sample(t)))
    node._on_states(codecs.neighbour_states_msg([
        (t, j, s.x, s.y, s.phi, s.v, s.w) for j, s in heard]))
    node._on_broadcasts(codecs.neighbour_broadcasts_msg([]))


def test_the_node_publishes_what_its_runtime_returns(node, swap4):
    feed_period(node, swap4, 0, [])
    topics = [topic for topic, _ in node.sent]
    assert topics == ['/robot_1/radio/broadcast', '/robot_1/cmd_wheel_torque',
                      '/robot_1/internals']
    runtime, _ = runtimes(swap4)
    own = start_state(swap4.robots[0])
    # The state the node decoded: its heading went through the odometry's quaternion.
    own = dataclasses.replace(own, phi=codecs.planar_state(codecs.odometry(
        0.0, '/robot_1', own.x, own.y, own.phi, own.v, own.w))[3])
    runtime.handle(0.0, 'own', (0.0, own))
    runtime.handle(0.0, 'reference', (0.0, swap4.reference.sample(0.0)))
    broadcast, = runtime.handle(0.0, 'states', [])
    command, internals = runtime.handle(0.0, 'broadcasts', [])
    assert isinstance(broadcast, Broadcast) and isinstance(command, WheelCommand)
    assert isinstance(internals, Internals)
    _, sent_broadcast = node.sent[0]
    assert codecs.broadcast_row(sent_broadcast) == codecs.broadcast_row(codecs.broadcast_msg(
        0.0, own, broadcast.reference, broadcast.shared))
    assert codecs.torques(node.sent[1][1])[1:] == (command.tau_right, command.tau_left)


def test_a_stop_and_the_recovery_leave_the_node_running(node, swap4):
    own = start_state(swap4.robots[0])
    touching = dataclasses.replace(own, x=own.x + 0.5 * swap4.pair(1, 2).a)
    feed_period(node, swap4, 0, [(2, touching)])   # error: a neighbour within a_ij
    feed_period(node, swap4, 1, [])                # info: the law runs again
    feed_period(node, swap4, 2, [(2, touching)])   # error again
    commands = [msg for topic, msg in node.sent if topic == '/robot_1/cmd_wheel_torque']
    assert len(commands) == 3 and node.runtime.k == 3
    assert node.runtime.stopped_reason == 'safety violation'


def test_with_an_external_plant_it_reads_its_robot_sides_odometry():
    """odometry_topic: the subscription, and what is refused, are on formation/odom."""
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    with harnessed_node(FormationControllerNode, scenario, CONTROLLER, mode='realtime',
                        plants='external') as controller:
        assert '/robot_1/formation/odom' in [s.topic_name for s in controller.subscriptions]
        assert '/robot_1/odom' not in [s.topic_name for s in controller.subscriptions]
        controller._on_odom(codecs.odometry(0.0, '/robot_1', float('nan'), 0.0, 0.0, 0.0, 0.0))
        assert controller.rejected['formation/odom'] == 1


@pytest.mark.parametrize('topic', ['/robot_1/odom', '~/odom', 'odom/', ''])
def test_an_odometry_topic_not_relative_to_the_robot_is_refused(topic):
    assert state_after_configure(FormationControllerNode, odometry_topic=topic) == 'unconfigured'


def test_after_a_pause_the_neighbours_broadcasts_on_the_new_time_are_taken():
    """Realtime: a pause moves the trial's start 2 s later (``/trial/start_time``). A
    neighbour's broadcasts on the new time replace the one from before the pause
    (which, held at its old stamp, would be used for as long as the pause lasted),
    and one still stamped on the old time is refused."""
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml')
    own = start_state(scenario.robots[0])
    pair = scenario.pair(1, 2)
    near = dataclasses.replace(own, x=own.x + 0.5 * (pair.a + pair.b))
    terms = SharedTerms(2, (1.0, 2.0), (0.1, 0.2), 0.3, 0.4, 0.05, (0.01, 0.02))

    def broadcast(t):
        return codecs.neighbour_broadcasts_msg(
            [codecs.broadcast_msg(t, near, (0.0, 0.0), terms)])
    with harnessed_node(FormationControllerNode, scenario, CONTROLLER,
                        mode='realtime') as controller:
        now = controller.get_clock().now().nanoseconds
        controller._on_trial_start(codecs.time_of_ns(now - 4 * 10**9))
        controller._on_broadcasts(broadcast(3.99))
        controller._on_trial_start(codecs.time_of_ns(now - 2 * 10**9))
        controller._on_broadcasts(broadcast(2.0))
        assert not controller.rejected
        controller._on_broadcasts(broadcast(4.01))
        assert list(controller.rejected.values()) == [1]
        known, _ = controller.runtime.memory.select(2.02, own)
        assert [round(kn.age, 9) for kn in known] == [0.02]
