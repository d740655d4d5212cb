"""Bags without ROS processes: the writer read back by an independent reader, a
writer killed by SIGKILL and its bag recovered, the analysis of a bag made from the
centralized simulation, bad input to the analysis, the comparison, and the pieces
of the topic inspector and the marker view."""

import json
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

from formation_trials import analyze
from formation_trials.bag import (PROVENANCE_TOPIC, SCENARIO_TOPIC, BagWriter, QosSettings,
                                      bag_contents)
from formation_controller.conversions import BROADCAST_FIELDS, INTERNAL_FIELDS
from formation_trials.markers import marker_array
from formation_trials.programs import analyze as analyze_program, baginfo, compare, recover
from formation_common.names import robot_namespace
from formation_controller.scenario import load_scenario
from formation_controller.simulation import simulate
from formation_trials.topics import message_to_plain, rate_figures
from formation_trials.trial_figures import link_status, links
from formation_common.records import pack_records
from reference_generator.conversions import reference_to_msg
from robot_sim_node.conversions import odometry, stamp
from trial_checks import scenario_file


def read_ros2_messages(path):
    """``(topic, decoded message)`` of an MCAP file, by mcap's own ROS 2 decoder."""
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            yield channel.topic, decoded


EXCHANGE = QosSettings('reliable', 'transient_local', 100)
START_NS = 1_700_000_000_000_000_000


def short_scenario(tmp_path, duration_s=1.0, **changes):
    return scenario_file(tmp_path, 'swap4', duration_s=duration_s, control_period_s=0.02,
                         **changes)


def write_bag_of_simulation(path, scenario_path, skip=(), mode='lockstep', lost=None):
    """A bag as the recorder writes it, of the centralized simulation of ``scenario_path``:
    reference, odometry and internals (phi_e, Theta_hat and torques from the trace, the
    rest zero), one period every 20 ms of receive time. ``skip``: topics left out.
    ``lost``, a set of ``(period, sender, receiver)``: the bag also holds the relay's
    ``radio/neighbour_broadcasts``, every broadcast in range delivered but these."""
    scenario = load_scenario(scenario_path)
    trace = simulate(scenario)
    radii = [spec.comm_radius for spec in scenario.robots]
    writer = BagWriter(path)
    writer.write_text(SCENARIO_TOPIC, START_NS, scenario_path.read_text())
    writer.write_text(PROVENANCE_TOPIC, START_NS, json.dumps({'mode': mode}))
    topics = [('/reference', 'std_msgs/msg/Float64MultiArray')]
    for spec in scenario.robots:
        ns = robot_namespace(spec.id)
        topics += [(f'{ns}/odom', 'nav_msgs/msg/Odometry'),
                   (f'{ns}/internals', 'std_msgs/msg/Float64MultiArray')]
        if lost is not None:
            topics.append((f'{ns}/radio/neighbour_broadcasts', 'std_msgs/msg/Float64MultiArray'))
    for topic, kind in topics:
        if topic not in skip:
            writer.add_topic(topic, kind, [EXCHANGE])
    for k, t in enumerate(trace.t):
        now = START_NS + k * 20_000_000
        if '/reference' not in skip:
            writer.write('/reference', now, serialize_message(
                reference_to_msg(scenario.reference.sample(t))))
        for c, spec in enumerate(scenario.robots):
            ns = robot_namespace(spec.id)
            if f'{ns}/odom' not in skip:
                writer.write(f'{ns}/odom', now, serialize_message(odometry(
                    t, ns, trace.x[k, c], trace.y[k, c], trace.yaw[k, c], trace.v[k, c],
                    trace.w[k, c])))
            record = dict.fromkeys(INTERNAL_FIELDS, 0.0)
            record.update(t=t, phi_e=trace.phi_e[k, c], tau_right=trace.torque[k, c, 0],
                          tau_left=trace.torque[k, c, 1],
                          **{f'theta_hat_{m}': trace.theta_hat[k, c, m] for m in range(6)})
            if f'{ns}/internals' not in skip:
                writer.write(f'{ns}/internals', now, serialize_message(
                    pack_records(INTERNAL_FIELDS, [[record[f] for f in INTERNAL_FIELDS]])))
            if lost is not None:
                senders = [scenario.robots[j].id for j, i in links(trace, radii, k) if i == c]
                rows = [[t, j] + [0.0] * (len(BROADCAST_FIELDS) - 2) for j in senders
                        if (k, j, spec.id) not in lost]
                writer.write(f'{ns}/radio/neighbour_broadcasts', now, serialize_message(
                    pack_records(BROADCAST_FIELDS, rows)))
    writer.close()
    return trace


@pytest.fixture(scope='module')
def simulated_bag(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('simbag')
    scenario_path = short_scenario(tmp)
    trace = write_bag_of_simulation(tmp / 'bag', scenario_path)
    return tmp / 'bag', scenario_path, trace


def test_bag_reads_back_with_an_independent_reader(simulated_bag):
    path, scenario_path, trace = simulated_bag
    periods = len(trace.t)
    counts = {}
    first = {}
    for topic, message in read_ros2_messages(path / 'bag.mcap'):
        counts[topic] = counts.get(topic, 0) + 1
        first.setdefault(topic, message)
    assert counts[SCENARIO_TOPIC] == counts[PROVENANCE_TOPIC] == 1
    assert first[SCENARIO_TOPIC].data == scenario_path.read_text()
    for topic in ['/reference'] + [f'/robot_{i}/{kind}' for i in (1, 2, 3, 4)
                                   for kind in ('odom', 'internals')]:
        assert counts[topic] == periods, topic
    odom = first['/robot_1/odom']
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == (trace.x[0, 0], trace.y[0, 0])
    assert odom.header.frame_id == 'map' and odom.child_frame_id == 'robot_1/base_link'
    assert first['/reference'].layout.dim[1].label.startswith('t,x,y,')
    metadata = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['storage_identifier'] == 'mcap' and metadata['version'] == 9
    topics = {entry['topic_metadata']['name']: entry
              for entry in metadata['topics_with_message_count']}
    odom_meta = topics['/robot_1/odom']
    assert odom_meta['message_count'] == periods
    assert odom_meta['topic_metadata']['type'] == 'nav_msgs/msg/Odometry'
    assert odom_meta['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    qos = odom_meta['topic_metadata']['offered_qos_profiles'][0]
    assert (qos['reliability'], qos['durability'], qos['depth']) == \
        ('reliable', 'transient_local', 100)


def test_baginfo_lists_topics_counts_and_scenario(simulated_bag, capsys):
    path, _, trace = simulated_bag
    assert baginfo.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert 'scenario: swap4, 4 robots, 1.0 s' in out
    assert any(line.split() == ['/robot_3/odom', 'nav_msgs/msg/Odometry', str(len(trace.t))]
               for line in out.splitlines())
    assert baginfo.main([str(path / 'absent')]) == 2


WRITER = textwrap.dedent('''
    import sys, time
    from formation_trials.bag import BagWriter
    writer = BagWriter(sys.argv[1])
    writer.add_topic('/counter', 'std_msgs/msg/String')
    sent = 0
    while True:
        for _ in range(50):
            writer.write_text('/counter', time.time_ns(), str(sent))
            sent += 1
        writer.flush()
        print(sent, flush=True)
        time.sleep(0.05)
''')


def test_bag_of_a_writer_killed_by_sigkill_is_recovered(tmp_path):
    """Everything flushed before the SIGKILL is in the recovered bag, which rosbags and
    the independent reader open; the unfinished bag itself is refused with advice."""
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-c', WRITER, str(bag)], stdout=subprocess.PIPE,
                            text=True)
    try:
        flushed = 0
        while flushed < 500:
            flushed = int(proc.stdout.readline())
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not (bag / 'metadata.yaml').exists()
    assert analyze_program.main([str(bag), '--out', str(tmp_path / 'a')]) == 2

    assert recover.main([str(bag)]) == 0
    recovered = tmp_path / 'bag.recovered'
    contents = bag_contents(recovered)
    kept = contents.topics['/counter'][1]
    assert kept >= flushed
    values = [int(m.data) for _, m in read_ros2_messages(recovered / 'bag.recovered.mcap')]
    assert values == list(range(kept))


def test_analysis_of_a_bag_equals_the_simulation_it_holds(simulated_bag, tmp_path):
    path, _, trace = simulated_bag
    out = tmp_path / 'analysis'
    assert analyze_program.main([str(path), '--out', str(out)]) == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    result = analyze.analyse_bag(path)
    assert np.array_equal(result.trace.x, trace.x) and np.array_equal(result.trace.y, trace.y)
    assert np.array_equal(result.trace.theta_hat, trace.theta_hat)
    assert metrics['periods'] == len(trace.t)
    assert metrics['min_clearance_m'] == pytest.approx(float(np.min(
        [np.hypot(trace.x[:, i] - trace.x[:, j], trace.y[:, i] - trace.y[:, j]) - 2.0
         for i in range(4) for j in range(i + 1, 4)])), abs=0)
    for name in ('metrics.json', 'samples.csv', 'paths.png', 'errors.png', 'clearance.png',
                 'torques.png', 'parameters.png', 'formation.png', 'comm_graph.png',
                 'animation.gif', 'provenance.json', 'scenario.yaml'):
        assert (out / name).stat().st_size > 0, name
    assert (out / 'animation.gif').read_bytes()[:6] == b'GIF89a'


def test_the_communication_graph_tells_lost_links_from_delivered_ones(simulated_bag, tmp_path):
    """Who heard whom comes from the relay's deliveries recorded in the bag; a bag
    without them (or a centralized simulation) shows the links in range."""
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    scenario = load_scenario(scenario_path)
    radii = [spec.comm_radius for spec in scenario.robots]
    ids = [spec.id for spec in scenario.robots]
    trace = simulate(scenario)

    def by_id(pairs):
        return {(ids[j], ids[i]) for j, i in pairs}

    in_range = {k: by_id(links(trace, radii, k)) for k in range(len(trace.t))}
    lost = {(3, *sorted(in_range[3])[0]), (3, *sorted(in_range[3])[-1]),
            (7, *sorted(in_range[7])[1])}
    write_bag_of_simulation(tmp_path / 'bag', scenario_path, lost=lost)
    result = analyze.analyse_bag(tmp_path / 'bag')
    assert sorted(result.heard) == list(range(len(trace.t)))
    for k in range(len(trace.t)):
        delivered, missing = link_status(result.trace, radii, k, result.heard)
        assert by_id(missing) == {(j, i) for kk, j, i in lost if kk == k}
        assert by_id(delivered) == in_range[k] - by_id(missing)
    assert analyze_program.main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'),
                         '--no-animation']) == 0
    assert (tmp_path / 'out' / 'comm_graph.png').stat().st_size > 0
    assert analyze.analyse_bag(simulated_bag[0]).heard is None
    assert link_status(trace, radii, 3) == (links(trace, radii, 3), [])


def test_realtime_bag_is_sampled_by_receive_time(tmp_path):
    """As the runner files a realtime trial: the latest of everything at every period of
    receive time; here every period arrives 20 ms after the one before."""
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    trace = write_bag_of_simulation(tmp_path / 'bag', scenario_path, mode='realtime')
    result = analyze.analyse_bag(tmp_path / 'bag')
    assert result.mode == 'realtime'
    rows = len(result.trace.t)
    # The last period is never followed by a tick of receive time.
    assert rows == len(trace.t) - 1
    assert np.array_equal(result.trace.x, trace.x[:rows])
    assert any('ends at' in note for note in result.notes)


def test_analysis_of_a_simulate_output_directory(tmp_path):
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    from formation_trials.programs.simulate import main as simulate_main
    assert simulate_main([str(scenario_path), '--out', str(tmp_path / 'sim'), '--quiet']) == 0
    assert analyze_program.main([str(tmp_path / 'sim'), '--out', str(tmp_path / 'again'),
                         '--no-animation']) == 0
    assert (json.loads((tmp_path / 'sim' / 'metrics.json').read_text())
            == json.loads((tmp_path / 'again' / 'metrics.json').read_text()))


def one_error_line(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('analyze: '), err
    assert 'Traceback' not in err
    return lines[0]


def test_bad_sources_get_one_line_and_status_2(simulated_bag, tmp_path, capsys):
    path, _, _ = simulated_bag
    out = str(tmp_path / 'out')
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    noise = tmp_path / 'noise.mcap'
    noise.write_bytes(np.random.default_rng(1).bytes(5000))
    text = tmp_path / 'notes.txt'
    text.write_text('not a bag\n')
    truncated = tmp_path / 'truncated'
    truncated.mkdir()
    (truncated / 'metadata.yaml').write_bytes((path / 'metadata.yaml').read_bytes())
    data = (path / 'bag.mcap').read_bytes()
    (truncated / 'bag.mcap').write_bytes(data[:len(data) // 2])
    (tmp_path / 'nothing').mkdir()
    (tmp_path / 'no_bag').mkdir()
    (tmp_path / 'no_bag' / 'provenance.json').write_text(json.dumps({'mode': 'lockstep'}))
    cases = {
        'missing': tmp_path / 'absent',
        'empty file': empty,
        'random bytes': noise,
        'not a bag': text,
        'truncated': truncated,
        'empty directory': tmp_path / 'nothing',
        'trial run with --no-bag': tmp_path / 'no_bag',
    }
    said = {}
    for label, source in cases.items():
        assert analyze_program.main([str(source), '--out', out]) == 2, label
        said[label] = one_error_line(capsys)
    print('\n' + '\n'.join(f'{label}: {line}' for label, line in said.items()))


def test_bag_without_scenario_asks_for_one(tmp_path, capsys):
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/reference', 'std_msgs/msg/Float64MultiArray', [EXCHANGE])
    writer.close()
    assert analyze_program.main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out')]) == 2
    assert '--scenario' in one_error_line(capsys)


def test_bag_lacking_topics_is_analysed_as_far_as_it_goes(tmp_path, capsys):
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    write_bag_of_simulation(tmp_path / 'bag', scenario_path,
                            skip=('/robot_3/odom', '/robot_2/internals'))
    out = tmp_path / 'out'
    assert analyze_program.main([str(tmp_path / 'bag'), '--out', str(out), '--no-animation']) == 0
    err = capsys.readouterr().err
    assert 'missing: /robot_3/odom' in err and 'missing: /robot_2/internals' in err
    assert 'Traceback' not in err
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['robots'] == [1, 2, 4]
    assert metrics['periods'] == 21
    assert metrics['lyapunov_initial'] is None   # robot 2's internals are not there

    write_bag_of_simulation(tmp_path / 'no_reference', scenario_path, skip=('/reference',))
    assert analyze_program.main([str(tmp_path / 'no_reference'), '--out', str(out)]) == 2
    assert 'missing: /reference' in one_error_line(capsys)


def test_recover_refuses_what_is_not_mcap(tmp_path, capsys):
    noise = tmp_path / 'noise'
    noise.mkdir()
    (noise / 'noise.mcap').write_bytes(b'\x00' * 100)
    assert recover.main([str(noise)]) == 2
    assert recover.main([str(tmp_path / 'absent')]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith('recover: ') for line in lines)


def test_compare_puts_runs_side_by_side(tmp_path, capsys):
    from formation_trials.programs.simulate import main as simulate_main
    base = short_scenario(tmp_path, duration_s=0.4)
    other = tmp_path / 'other.yaml'
    data = yaml.safe_load(base.read_text())
    data['controller']['k_phi'] = 2.0
    other.write_text(yaml.safe_dump(data))
    for name, path in (('a', base), ('b', other)):
        assert simulate_main([str(path), '--out', str(tmp_path / name), '--quiet']) == 0
    capsys.readouterr()
    out = tmp_path / 'cmp'
    assert compare.main([str(tmp_path / 'a'), str(tmp_path / 'b'), '--labels', 'k1', 'k2',
                         '--out', str(out)]) == 0
    table = capsys.readouterr().out
    assert table.splitlines()[0] == '| metric | k1 | k2 |'
    rows = {line.split(' | ')[0].strip('| '): line for line in table.splitlines()[2:]}
    expected = json.loads((tmp_path / 'b' / 'metrics.json').read_text())['min_clearance_m']
    assert f'{expected:.4g}' in rows['min clearance [m]']
    assert (out / 'comparison.png').stat().st_size > 0
    assert (out / 'comparison.csv').read_text().startswith('metric,k1,k2\n')
    assert compare.main([str(tmp_path / 'a'), str(tmp_path), '--out', str(out)]) == 2


def test_inspector_pieces():
    plain = message_to_plain(odometry(1.5, '/robot_2', 1.0, 2.0, 0.0, 0.5, 0.1))
    assert plain['header']['stamp'] == {'sec': 1, 'nanosec': 500_000_000}
    assert plain['child_frame_id'] == 'robot_2/base_link'
    assert len(plain['pose']['covariance']) == 36
    yaml.safe_dump(plain)
    rate, low, high, std, n = rate_figures([0.0, 0.1, 0.2, 0.3, 0.5])
    assert (rate, low, high, n) == (pytest.approx(8.0), pytest.approx(0.1), pytest.approx(0.2), 4)
    assert rate_figures([1.0]) is None


def test_markers_show_links_in_range_only(tmp_path):
    scenario = load_scenario(short_scenario(tmp_path))
    # Robots 1 and 2 are 5 m apart (Rc = 6 m: they hear each other), 3 and 4 far away.
    states = {1: (0.0, 0.0, 0.0), 2: (5.0, 0.0, 0.0), 3: (30.0, 0.0, 0.0), 4: (60.0, 0.0, 0.0)}
    markers = marker_array(scenario, states, scenario.reference.sample(0.0), stamp(0.0))
    by_ns = {}
    for m in markers.markers:
        by_ns.setdefault(m.ns, []).append(m)
    assert len(by_ns['safety_circle']) == 4
    assert by_ns['safety_circle'][0].scale.x == 2.0 * scenario.robots[0].safety_radius
    links = by_ns['links'][0].points
    assert len(links) == 4   # 1 -> 2 and 2 -> 1, two points each
    assert {(p.x, p.y) for p in links} == {(0.0, 0.0), (5.0, 0.0)}
    assert all(m.header.frame_id == 'map' for m in markers.markers)
