"""Recording a real distributed trial, in real processes: the runner's bag (with the
live /tf of the dynamics nodes) read back by an independent reader, the analysis of that bag against the runner's own metrics, a
second recorder started on its own and killed by SIGKILL mid-trial, the replay of
the bag and the topic inspector on it."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosgraph_msgs.msg import Clock
from formation_interfaces.msg import ReferenceSample

from formation_trials import analyze
from formation_tools.bag import PROVENANCE_TOPIC, SCENARIO_TOPIC, bag_contents
from formation_trials.recorder import trial_topics
from formation_trials.programs import analyze as analyze_program, recover
from formation_lab.scenario import load_scenario
from formation_trials.trial_figures import link_status, links
from formation_common.codecs import reference_from_msg, seconds
from formation_common.qos import EXCHANGE_QOS
from trial_checks import UDP_ONLY, scenario_file

PERIODS = 201   # 4 s at 20 ms, t = 0 included

#: A real trial, replays and inspections: about two minutes on this machine.
pytestmark = pytest.mark.slow


def decoded(path):
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages():
            yield channel.topic, message.log_time, msg


def trial_env(domain):
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('ROS_LOCALHOST_ONLY', None)
    return env


@pytest.fixture(scope='module')
def recorded_trial(tmp_path_factory):
    """A 4 s lockstep swap4 at 20 ms through the runner (recording to out/bag), with a
    second recorder started on its own (``--all``) and killed by SIGKILL mid-trial."""
    tmp = tmp_path_factory.mktemp('recorded')
    scenario_path = scenario_file(tmp, 'swap4', duration_s=4.0, control_period_s=0.02)
    env = trial_env(random.Random(os.getpid() * 31).randrange(1, 101))
    out = tmp / 'trial'
    killed_bag = tmp / 'killed'
    runner = subprocess.Popen(
        [sys.executable, '-m', 'formation_trials.programs.run', str(scenario_path),
         '--out', str(out), '--quiet'], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log = open(tmp / 'standalone.log', 'w')
    standalone = subprocess.Popen(
        [sys.executable, '-m', 'formation_trials.recorder', str(killed_bag), '--all',
         '--flush-period-s', '0.5'], env={**env, **UDP_ONLY}, stdout=log,
        stderr=subprocess.STDOUT)
    killed_at_ns = None
    try:
        mcap = killed_bag / 'killed.mcap'
        deadline = time.monotonic() + 600
        # Kill it once the trial is under way (its odometry is reaching the file).
        while time.monotonic() < deadline and runner.poll() is None:
            if mcap.exists() and mcap.stat().st_size > 200_000:
                time.sleep(1.0)
                killed_at_ns = time.time_ns()
                standalone.send_signal(signal.SIGKILL)
                break
            time.sleep(0.1)
        output, _ = runner.communicate(timeout=600)
    finally:
        for proc in (standalone, runner):
            if proc.poll() is None:
                proc.kill()
            proc.wait()
        log.close()
    assert runner.returncode == 0, output[-3000:]
    return {'scenario_path': scenario_path, 'out': out, 'killed_bag': killed_bag,
            'killed_at_ns': killed_at_ns, 'runner_output': output}


def test_trial_bag_holds_every_topic_with_its_messages(recorded_trial):
    out = recorded_trial['out']
    scenario = load_scenario(recorded_trial['scenario_path'])
    counts, first, last_clock = {}, {}, None
    for topic, _, msg in decoded(out / 'bag' / 'bag.mcap'):
        counts[topic] = counts.get(topic, 0) + 1
        first.setdefault(topic, msg)
        if topic == '/clock':
            last_clock = msg
    recorded = {topic for topic, _ in trial_topics(scenario, 'lockstep')}
    # /e_stop is recorded too, and empty: nobody stopped this trial.
    assert recorded - {'/e_stop'} | {SCENARIO_TOPIC, PROVENANCE_TOPIC} == set(counts)
    print('\nmessages per topic:', json.dumps(counts, sort_keys=True))
    per_period = ('internals', 'cmd_wheel_torque', 'radio/broadcast', 'radio/neighbour_broadcasts')
    for topic in ['/reference', '/clock'] + [f'/robot_{i}/{kind}' for i in (1, 2, 3, 4)
                                             for kind in per_period]:
        assert counts[topic] == PERIODS, topic
    for i in (1, 2, 3, 4):
        # The dynamics node also publishes the state after the last command.
        assert counts[f'/robot_{i}/odom'] in (PERIODS, PERIODS + 1)
    # One /tf per odometry message, live from each dynamics node: its base and wheels.
    assert counts['/tf'] == sum(counts[f'/robot_{i}/odom'] for i in (1, 2, 3, 4))
    assert [(t.header.frame_id, t.child_frame_id) for t in first['/tf'].transforms][0][0] == 'map'
    assert {t.child_frame_id.partition('/')[2] for t in first['/tf'].transforms} == {
        'base_link', 'right_wheel', 'left_wheel'}
    assert counts['/tf_static'] == 4
    assert first['/tf_static'].transforms[0].child_frame_id.endswith('/caster')
    assert seconds(last_clock.clock) == pytest.approx(4.0)
    ref = reference_from_msg(first['/reference'])
    assert ref == scenario.reference.sample(0.0)
    odom = first['/robot_2/odom']
    spec = scenario.robot(2)
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == pytest.approx(
        spec.initial_pose[:2], abs=1e-12)
    assert first['/robot_2/cmd_wheel_torque'].name == ['right_wheel_joint', 'left_wheel_joint']
    assert first[SCENARIO_TOPIC].data == recorded_trial['scenario_path'].read_text()
    provenance = json.loads(first[PROVENANCE_TOPIC].data)
    assert provenance['mode'] == 'lockstep' and 'params_yaml' in provenance
    assert '/robot_1/formation_controller' in provenance['params_yaml']
    metadata = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())
    info = metadata['rosbag2_bagfile_information']
    assert '/e_stop' in {e['topic_metadata']['name'] for e in info['topics_with_message_count']}
    entry = next(e for e in info['topics_with_message_count']
                 if e['topic_metadata']['name'] == '/robot_1/internals')
    qos = entry['topic_metadata']['offered_qos_profiles'][0]
    assert (qos['reliability'], qos['durability']) == ('reliable', 'transient_local')
    size = sum(f.stat().st_size for f in (out / 'bag').iterdir())
    print(f'bag of {PERIODS} periods, 4 robots: {size / 1e6:.2f} MB')


def test_analysis_of_the_bag_equals_the_runners_own_outputs(recorded_trial, tmp_path):
    out = recorded_trial['out']
    again = tmp_path / 'again'
    assert analyze_program.main([str(out / 'bag'), '--out', str(again), '--no-animation']) == 0
    mine = json.loads((again / 'metrics.json').read_text())
    runner = json.loads((out / 'metrics.json').read_text())
    assert set(mine) == set(runner)
    timing = 'timing'   # wall-clock figures: the bag's receive times, not the runner's clock
    assert {k: v for k, v in mine.items() if k != timing} == \
        {k: v for k, v in runner.items() if k != timing}
    assert set(mine[timing]) == set(runner[timing])
    assert (again / 'samples.csv').read_bytes() == (out / 'samples.csv').read_bytes()
    # The output directory of the trial is analysed through its bag as well.
    assert analyze_program.main([str(out), '--out', str(tmp_path / 'dir'), '--no-animation']) == 0


def test_a_lossless_trials_deliveries_are_every_link_in_range(recorded_trial):
    """The relay's recorded deliveries, period by period, against the range rule on
    the true positions."""
    result = analyze.analyse_bag(recorded_trial['out'] / 'bag')
    radii = [spec.comm_radius for spec in result.scenario.robots]
    assert sorted(result.heard) == list(range(PERIODS))
    for k in range(PERIODS):
        delivered, lost = link_status(result.trace, radii, k, result.heard)
        assert lost == [] and delivered == sorted(links(result.trace, radii, k)), k


def test_recorder_killed_mid_trial_loses_at_most_its_last_second(recorded_trial, tmp_path):
    bag = recorded_trial['killed_bag']
    assert recorded_trial['killed_at_ns'] is not None, 'the trial ended before the kill'
    assert not (bag / 'metadata.yaml').exists()
    recovered = tmp_path / 'recovered'
    assert recover.main([str(bag), '--out', str(recovered)]) == 0
    contents = bag_contents(recovered)   # rosbags opens it
    metadata = yaml.safe_load((recovered / 'metadata.yaml').read_text())
    custom = metadata['rosbag2_bagfile_information']['custom_data']
    assert json.loads(custom['provenance'])['command_line'].startswith('trial_recorder ')
    assert contents.topics['/robot_1/odom'][0] == 'nav_msgs/msg/Odometry'
    assert contents.topics['/robot_1/odom'][1] > 0
    last = max(log_time for _, log_time, _ in decoded(recovered / 'recovered.mcap'))
    lost_s = (recorded_trial['killed_at_ns'] - last) * 1e-9
    print(f'\nkilled recorder: {sum(c for _, c in contents.topics.values())} messages kept, '
          f'the last received {lost_s:.2f} s before the SIGKILL (flush period 0.5 s)')
    # Flushed every 0.5 s; the rest is the scheduling of a loaded 2-core machine.
    assert lost_s < 2.0


def test_replay_publishes_the_bag_with_its_timing(recorded_trial, ros_node, ros_processes):
    node, executor = ros_node
    bag = recorded_trial['out'] / 'bag'
    clocks, references = [], []
    node.create_subscription(Clock, '/clock', lambda m: clocks.append(
        (time.monotonic(), seconds(m.clock))), EXCHANGE_QOS)
    node.create_subscription(ReferenceSample, '/reference', lambda m: references.append(m),
                             EXCHANGE_QOS)
    replay = subprocess.Popen([sys.executable, '-m', 'formation_tools.programs.replay', str(bag),
                               '--rate', '2'], env=ros_processes.env, stderr=subprocess.PIPE,
                              text=True)
    try:
        deadline = time.monotonic() + 120
        while replay.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        if replay.poll() is None:
            replay.kill()
        _, err = replay.communicate()
    assert replay.returncode == 0, err
    assert [t for _, t in clocks] == pytest.approx([0.02 * k for k in range(PERIODS)])
    assert len(references) == PERIODS
    recorded = [stamp for topic, stamp, _ in decoded(bag / 'bag.mcap') if topic == '/clock']
    span = (recorded[-1] - recorded[0]) * 1e-9
    replayed = clocks[-1][0] - clocks[0][0]
    print(f'\nreplay at rate 2: recorded /clock span {span:.2f} s, replayed in {replayed:.2f} s')
    # Paced, not flushed out at once (that takes well under a second). Beside the
    # suite's other worker the subscriber's first callbacks may run late: 0.82 of the
    # span was seen once (when the replay's pacing still began before it opened the bag).
    assert replayed >= 0.7 * span / 2


def test_a_looping_replay_starts_the_bag_again_until_interrupted(recorded_trial, ros_node,
                                                                 ros_processes):
    node, executor = ros_node
    clocks = []
    node.create_subscription(Clock, '/clock', lambda m: clocks.append(seconds(m.clock)),
                             EXCHANGE_QOS)
    replay = subprocess.Popen([sys.executable, '-m', 'formation_tools.programs.replay',
                               str(recorded_trial['out'] / 'bag'), '--topics', '/clock',
                               '--rate', '2', '--loop'], env=ros_processes.env,
                              stderr=subprocess.PIPE, text=True)

    def jumps():
        return [i for i in range(1, len(clocks)) if clocks[i] < clocks[i - 1]]

    try:
        deadline = time.monotonic() + 120
        while len(jumps()) < 2 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        replay.send_signal(signal.SIGINT)
        _, err = replay.communicate(timeout=30)
    finally:
        if replay.poll() is None:
            replay.kill()
            replay.wait()
    assert replay.returncode == 0, err
    # Each pass runs to the trial's end and the next starts again at t = 0 (a message
    # or two may be missed where a busy machine delays this subscriber).
    passes = [clocks[a:b] for a, b in zip([0] + jumps(), jumps())]
    assert len(passes) == 2
    for one in passes:
        assert one[0] <= 0.1 and one[-1] == pytest.approx(4.0)
        assert len(one) >= 0.9 * PERIODS


def test_topics_lists_echoes_and_measures_a_replayed_trial(recorded_trial, ros_processes):
    """Also the live view: a marker node told nothing takes the scenario from the
    replayed /trial/scenario and draws the replayed robots."""
    bag = recorded_trial['out'] / 'bag'
    replay = subprocess.Popen([sys.executable, '-m', 'formation_tools.programs.replay', str(bag),
                               '--rate', '0.5', '--start-delay-s', '0', '--loop'],
                              env=ros_processes.env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    markers = subprocess.Popen([sys.executable, '-m', 'formation_trials.markers'],
                               env=ros_processes.env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        picture = ros_processes.run_module('formation_tools.programs.topics', 'echo',
                                           '/trial/markers', '--count', '20', timeout=60)
        # A participant whose first announcements a busy peer misses is announced
        # again every 3 s (Fast DDS's default period): 3 s of discovery once listed
        # the marker node's subscription without the replay's publisher.
        listing = ros_processes.run_module('formation_tools.programs.topics', 'list',
                                           '--wait-s', '7', timeout=60)
        echo = ros_processes.run_module('formation_tools.programs.topics', 'echo', '/robot_1/odom',
                                        '--count', '2', timeout=60)
        hz = ros_processes.run_module('formation_tools.programs.topics', 'hz', '/robot_1/odom',
                                      '--duration-s', '2.5', timeout=60)
    finally:
        for proc in (replay, markers):
            proc.kill()
            proc.wait()
    assert picture.returncode == 0, picture.stderr
    # The first pictures may come before every robot's odometry has been heard.
    shown = [d['markers'] for d in yaml.safe_load_all(picture.stdout) if d][-1]
    assert sorted(m['id'] for m in shown if m['ns'] == 'safety_circle') == [1, 2, 3, 4]
    assert all(m['header']['frame_id'] == 'map' for m in shown)
    assert listing.returncode == 0, listing.stderr
    lines = {line.split(' ')[0]: line for line in listing.stdout.splitlines()}
    assert lines['/robot_1/odom'].startswith('/robot_1/odom [nav_msgs/msg/Odometry] 1 publishers')
    assert '/clock [rosgraph_msgs/msg/Clock]' in lines['/clock']
    assert echo.returncode == 0, echo.stderr
    documents = [d for d in yaml.safe_load_all(echo.stdout) if d]
    assert len(documents) == 2 and documents[0]['child_frame_id'] == 'robot_1/base_link'
    assert hz.returncode == 0, hz.stderr
    assert 'average rate' in hz.stdout
    print('\n' + hz.stdout.strip().splitlines()[-1])
