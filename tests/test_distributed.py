"""The distributed system in real processes: the range relay, one robot's nodes
started by hand, and whole trials in lockstep and in realtime."""

import dataclasses
import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from formation_interfaces.msg import (
    Broadcast, ControllerInternals, LoopCommand, LoopInternals, NeighbourBroadcasts,
    NeighbourStates, ReferenceSample)

from formation_common import codecs
from formation_common.codecs import WHEELS, odometry, reference_to_msg
from formation_common.values import RobotState, SharedTerms
from formation_trials.analyze import analyse_source
from formation_trials.exit_status import EXIT_STARVED, EXIT_UNSAFE
from formation_lab.metrics import compute_metrics
from formation_lab.samples import read_samples_csv
from formation_trials.params import write_params_file
from formation_tools import lifecycle_client
from formation_tools.lifecycle_client import TransitionFailed, change_states, get_states
from formation_trials.stalls import stall_report
from formation_common import names
from formation_lab.scenario import load_scenario
from formation_lab.simulation import make_radio, simulate
from formation_loops.torque_loop import FormationTorqueLoop
from formation_common.qos import EXCHANGE_QOS
from trial_checks import (DIAGNOSTICS_LISTEN_QOS, ROOT, largest_difference, latest_status,
                          SUITE_RATE_BOUND, UDP_ONLY, publish_trial_start, refusals,
                          scenario_file, spin_until, wait_for_line, wait_for_subscribers)

PERIOD = 0.01


def terms_of(rid):
    """Phase-1 terms of robot ``rid``, all zero."""
    return SharedTerms(rid, (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0, (0.0, 0.0))


def relay_params(path, radii):
    path.write_text(yaml.safe_dump({'/range_relay': {'ros__parameters': {
        'mode': 'lockstep', 'control_period_s': PERIOD, 'robot_ids': list(radii),
        'comm_radii_m': [float(r) for r in radii.values()]}}}))


def test_relay_delivers_exactly_within_the_receivers_radius(ros_processes, ros_node, tmp_path):
    """A scripted motion crosses every radius both ways; radii differ per robot, and
    the broadcasts claim false positions: only the true distance may count."""
    node, executor = ros_node
    radii = {1: 3.0, 2: 5.0, 3: 7.0}
    params = tmp_path / 'relay.yaml'
    relay_params(params, radii)
    ros_processes.start('formation_network', 'range_relay', '--params-file', str(params))
    odom_pubs = {r: node.create_publisher(Odometry, f'/robot_{r}/odom', EXCHANGE_QOS) for r in radii}
    cast_pubs = {r: node.create_publisher(Broadcast, f'/robot_{r}/radio/broadcast',
                                          EXCHANGE_QOS) for r in radii}
    got = {'states': {}, 'broadcasts': {}}
    # As rows (t, id, x, y): the relayed states at their true positions.
    decode = {'states': lambda msg: [(t, j, s.x, s.y) for t, j, s in
                                     codecs.states_from_msg(msg, len(radii))],
              'broadcasts': lambda msg: [(t, shared.id, s.x, s.y) for t, s, _, shared in
                                         codecs.broadcasts_from_msg(msg, len(radii))]}
    for r in radii:
        for kind, msg_type in (('states', NeighbourStates), ('broadcasts', NeighbourBroadcasts)):
            node.create_subscription(
                msg_type, f'/robot_{r}/radio/neighbour_{kind}',
                lambda msg, r=r, kind=kind: got[kind].setdefault(r, []).append(decode[kind](msg)),
                EXCHANGE_QOS)
    change_states(node, executor, ['/range_relay'], Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, ['/range_relay'], Transition.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, [f'/robot_{r}/odom' for r in radii]
                                + [f'/robot_{r}/radio/broadcast' for r in radii])
    assert spin_until(executor, lambda: all(
        node.count_publishers(f'/robot_{r}/radio/neighbour_{k}') >= 1
        for r in radii for k in ('states', 'broadcasts')), 20.0)
    time.sleep(0.5)   # the relay's side of the matching, which this graph view cannot see

    periods = 60
    def true_position(r, k):
        if r == 1:
            return 0.0, 0.0
        if r == 2:   # 1 m -> 9 m -> 1 m along x: crosses 3, 5 and 7 m both ways
            phase = k / (periods - 1)
            return 1.0 + 16.0 * min(phase, 1.0 - phase), 0.0
        return 0.0, 4.5

    for k in range(periods):
        t = k * PERIOD
        for r in radii:
            x, y = true_position(r, k)
            odom_pubs[r].publish(odometry(t, f'/robot_{r}', x, y, 0.0, 0.0, 0.0))
        assert spin_until(executor, lambda: all(len(got['states'].get(r, ())) > k for r in radii), 5.0)
        for r in radii:
            x, y = true_position(r, k)
            claimed = codecs.broadcast_msg(t, RobotState(x + 100.0, y - 100.0, 0.0, 0.0, 0.0),
                                           (0.0, 0.0), terms_of(r))
            cast_pubs[r].publish(claimed)
        assert spin_until(executor, lambda: all(len(got['broadcasts'].get(r, ())) > k
                                                for r in radii), 5.0)

    crossings = 0
    for receiver, radius in radii.items():
        previous = None
        for k in range(periods):
            xi, yi = true_position(receiver, k)
            expected = [j for j in radii if j != receiver
                        and math.hypot(xi - true_position(j, k)[0], yi - true_position(j, k)[1]) <= radius]
            states = got['states'][receiver][k]
            casts = got['broadcasts'][receiver][k]
            assert [int(row[1]) for row in states] == expected, (receiver, k)
            assert [int(row[1]) for row in casts] == expected, (receiver, k)
            for row in states:   # the states are the true odometry, not the claims
                assert (row[2], row[3]) == true_position(int(row[1]), k)
            hears_2 = 2 in expected
            crossings += previous is not None and hears_2 != previous
            previous = hears_2
    # Robot 2 entered and left the radius of robots 1 and 3 (and 3 of robot 2's own).
    assert crossings >= 4


def start_robot_1(ros_processes, tmp_path, *extra,
                  executables=(('formation_controller', 'formation_controller'),),
                  name='swap4_realtime_workaround'):
    """Start robot 1's ``executables`` by their console entry points, in its namespace,
    with the realtime params file of scenario ``name`` (and ``extra`` ROS arguments);
    returns the scenario. The default is the single-rate realization, whose controller
    commands wheel torques."""
    scenario = load_scenario(ROOT / 'scenarios' / f'{name}.yaml')
    params = tmp_path / 'params.yaml'
    write_params_file(scenario, params, mode='realtime')
    for package, executable in executables:
        ros_processes.start(package, executable, '-r', '__ns:=/robot_1', '--params-file',
                            str(params), *extra)
    return scenario


@pytest.mark.parametrize('name', ['swap4_realtime_workaround', 'swap4_realtime'])
def test_one_robot_started_by_hand_publishes_its_topics(ros_processes, ros_node, tmp_path, name):
    """Both nodes of robot 1 by their console entry points, as in the README, with the
    torque law in the controller or in a loop beside the robot (the dynamics node
    loads it by name); a transition they do not offer is refused without harm."""
    node, executor = ros_node
    scenario = start_robot_1(ros_processes, tmp_path, name=name, executables=(
        ('robot_sim_node', 'robot_sim'), ('formation_controller', 'formation_controller')))
    at_robot = scenario.torque_loop.at_robot
    heard = {}
    commands = ((('robot_loop/command', LoopCommand),
                 ('robot_loop/internals', LoopInternals)) if at_robot
                else (('cmd_wheel_torque', JointState),))
    topics = (('odom', Odometry), ('joint_states', JointState), *commands,
              ('radio/broadcast', Broadcast), ('internals', ControllerInternals))
    for topic, msg_type in topics:
        node.create_subscription(msg_type, f'/robot_1/{topic}',
                                 lambda msg, topic=topic: heard.setdefault(topic, msg), EXCHANGE_QOS)
    reference = node.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    fqns = ['/robot_1/robot_sim', '/robot_1/formation_controller']
    change_states(node, executor, fqns, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqns, Transition.TRANSITION_ACTIVATE)
    # As the reference generator: the trial's start instant (the loop beside the
    # motors needs it), and the reference from it.
    publish_trial_start(node)
    start = time.monotonic()
    node.create_timer(0.02, lambda: reference.publish(
        reference_to_msg(scenario.reference.sample(time.monotonic() - start))))
    assert spin_until(executor, lambda: len(heard) == len(topics), 20.0), sorted(heard)

    odom = heard['odom']
    assert odom.header.frame_id == 'map'
    assert odom.child_frame_id == 'robot_1/base_link'
    assert heard['joint_states'].name == list(WHEELS)
    if at_robot:
        t, values = codecs.loop_command(heard['robot_loop/command'],
                                        FormationTorqueLoop.COMMAND_FIELDS)
        assert all(map(math.isfinite, values))
        assert set(codecs.loop_internals_from_msg(heard['robot_loop/internals'])) == {
            't', 'tau_right', 'tau_left', *(f'theta_hat_{n}' for n in range(6)),
            'estimate_restarts'}
    else:
        cmd = heard['cmd_wheel_torque']
        assert cmd.name == list(WHEELS) and all(math.isfinite(tau) for tau in cmd.effort)
    # Stamped with the ROS time of the instant they hold for, in the world frame.
    for topic in ('radio/broadcast', 'internals'):
        assert heard[topic].header.frame_id == 'map' and heard[topic].header.stamp.sec > 0
    assert heard['radio/broadcast'].state.id == 1
    # A transition the active state does not offer (configure again, as a user may
    # ask by hand) is refused, and both nodes live on.
    for fqn in fqns:
        with pytest.raises(TransitionFailed, match='refused'):
            change_states(node, executor, [fqn], Transition.TRANSITION_CONFIGURE)
    heard.clear()
    assert spin_until(executor, lambda: len(heard) == len(topics), 10.0), sorted(heard)
    assert all(proc.poll() is None for proc, _ in ros_processes.procs)


class LosingLifecycleServer:
    """``/fake/change_state`` and ``/fake/get_state`` on a context of their own, spun
    in a thread. The first change_state request gets no answer (the callback's None
    makes rclpy raise instead of replying): with ``transitions_first`` the node has
    changed state anyway (a lost answer), else not (a lost request). With
    ``stale_state`` the first get_state is answered as if asked before the first
    request was taken (still unconfigured), and a request for a transition already
    done is refused, as a lifecycle node refuses it."""

    def __init__(self, transitions_first, stale_state=False):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fake', context=self.context)
        self.state = State.PRIMARY_STATE_UNCONFIGURED
        self.requests = 0
        self.transitions_first = transitions_first
        self.stale_state = stale_state
        self.node.create_service(ChangeState, '/fake/change_state', self._change)
        self.node.create_service(GetState, '/fake/get_state', self._get)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin)
        self.thread.start()

    def _change(self, request, response):
        self.requests += 1
        if self.requests > 1 and self.state == State.PRIMARY_STATE_INACTIVE:
            response.success = False
            return response
        if self.requests > 1 or self.transitions_first:
            self.state = State.PRIMARY_STATE_INACTIVE
        if self.requests == 1:
            return None
        response.success = True
        return response

    def _get(self, request, response):
        response.current_state.id = self.state
        if self.stale_state:
            self.stale_state = False
            response.current_state.id = State.PRIMARY_STATE_UNCONFIGURED
        return response

    def _spin(self):
        while self.running:
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except TypeError:   # the reply to the lost request
                pass

    def close(self):
        import rclpy
        self.running = False
        self.thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.mark.parametrize('transitions_first', [True, False], ids=['answer lost', 'request lost'])
def test_a_lost_lifecycle_answer_is_recovered_without_asking_twice_blindly(
        ros_node, monkeypatch, transitions_first):
    node, executor = ros_node
    monkeypatch.setattr(lifecycle_client, 'ANSWER_WAIT_S', 0.5)
    server = LosingLifecycleServer(transitions_first)
    try:
        change_states(node, executor, ['/fake'], Transition.TRANSITION_CONFIGURE, timeout=30.0)
    finally:
        server.close()
    assert server.state == State.PRIMARY_STATE_INACTIVE
    # Asked again only when the node was still where it started.
    assert server.requests == (1 if transitions_first else 2)


def test_a_refusal_of_a_request_sent_again_after_the_transition_is_no_failure(
        ros_node, monkeypatch):
    """The first request was taken after its node answered get_state: the request sent
    again is refused, but the node is where it was asked to go."""
    node, executor = ros_node
    monkeypatch.setattr(lifecycle_client, 'ANSWER_WAIT_S', 0.5)
    server = LosingLifecycleServer(transitions_first=True, stale_state=True)
    try:
        change_states(node, executor, ['/fake'], Transition.TRANSITION_CONFIGURE, timeout=30.0)
    finally:
        server.close()
    assert server.state == State.PRIMARY_STATE_INACTIVE and server.requests == 2


def test_states_are_asked_at_once_and_a_node_without_service_is_named(ros_node):
    node, executor = ros_node
    server = LosingLifecycleServer(transitions_first=True)
    try:
        assert get_states(node, executor, ['/fake']) == {'/fake': State.PRIMARY_STATE_UNCONFIGURED}
        with pytest.raises(TransitionFailed, match='/nobody: no lifecycle service'):
            get_states(node, executor, ['/fake', '/nobody'], timeout=1.0)
    finally:
        server.close()
    assert server.requests == 0   # asking changes nothing


@pytest.mark.slow
def test_lockstep_swap4_equals_centralized_simulation(ros_processes, tmp_path):
    """Every node its own process, lockstep: every position at every sample within
    1e-6 m of the centralized simulation run with the same control period, through the
    crossing (that the centralized run converges is tests/test_simulation.py's); no
    collision. (The lossy, delayed and loop-at-the-robot variants below run every node
    in one process: the nodes and their messages are the same, and the process
    boundary is this test's.)"""
    # 20 ms halves the wall time of 10 ms; 10 s covers the crossing (6.5-7.5 s).
    path = scenario_file(tmp_path, 'swap4', control_period_s=0.02, duration_s=10.0)
    out = tmp_path / 'trial'
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out', str(out),
                                      '--quiet', timeout=1200)
    assert result.returncode == 0, result.stderr[-3000:]
    central = simulate(load_scenario(path))
    worst = largest_difference(out, central, tmp_path)
    print(f'\nlockstep vs centralized: largest position difference {worst:.3g} m')
    assert worst <= 1e-6
    metrics = yaml.safe_load((out / 'metrics.json').read_text())
    assert metrics['collisions'] == 0
    assert metrics['final_position_error_m'] == pytest.approx(
        compute_metrics(central)['final_position_error_m'], abs=1e-6)
    provenance = yaml.safe_load((out / 'provenance.json').read_text())
    assert provenance['mode'] == 'lockstep'


def lossy_lockstep_and_centralized(ros_processes, tmp_path, path, delay_s, *options):
    """The lockstep trial of ``path``, every node in one process, with 10 % loss (seed
    1) and ``delay_s`` on every link (and the runner's ``options``), the centralized
    simulation with the same link model, and the largest position difference between
    them: ``(out, central, worst)``."""
    out = tmp_path / 'trial'
    result = ros_processes.run_module(
        'formation_trials.programs.run', str(path), '--out', str(out), '--quiet', '--loss', '0.1',
        '--delay-s', str(delay_s), '--seed', '1', '--processes', 'one', *options, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    scenario = load_scenario(path)
    central = simulate(scenario, radio=make_radio(scenario, delay_s=delay_s,
                                                  loss_probability=0.1, seed=1))
    return out, central, largest_difference(out, central, tmp_path)


@pytest.mark.slow
def test_lockstep_lossy_delayed_radio_equals_centralized_and_never_collides(ros_processes,
                                                                            tmp_path):
    """10 % seeded loss and 2 periods (40 ms) of delay through the real relay: the same
    trajectories as the centralized simulation with the same link model, over the
    crossing (the closest approach is within the first 15 s), and no collision."""
    # 20 ms halves the wall time of 10 ms; the single-rate law at 20 ms diverges with
    # 100 ms old neighbours (the centralized run: robot 3 at 2.06 s).
    path = scenario_file(tmp_path, 'swap4', control_period_s=0.02, duration_s=15.0)
    out, central, worst = lossy_lockstep_and_centralized(ros_processes, tmp_path, path, 0.04,
                                                         '--no-bag')
    print(f'\nlossy lockstep vs centralized: largest position difference {worst:.3g} m')
    assert worst <= 1e-6
    metrics = yaml.safe_load((out / 'metrics.json').read_text())
    assert metrics['collisions'] == 0 and metrics['min_clearance_m'] > 1.0
    provenance = yaml.safe_load((out / 'provenance.json').read_text())
    assert provenance['relay'] == {'delay_s': 0.04, 'loss_probability': 0.1, 'seed': 1}


@pytest.mark.slow
def test_lockstep_torque_loop_at_robot_with_prediction_equals_centralized(ros_processes,
                                                                          tmp_path):
    """The torque loop in the dynamics nodes (loaded through the entry-point group),
    the kinematic command from the controllers, neighbours 4 periods late with 10 %
    loss and predicted to the instant of use: the same trajectories, bit for bit, and
    the same phi_II (which reads each loop's Theta_hat from robot_loop/internals)."""
    path = scenario_file(tmp_path, 'swap4', control_period_s=0.02, duration_s=15.0,
                         torque_loop={'at': 'robot', 'period_s': 0.001},
                         neighbour_prediction=True)
    out, central, worst = lossy_lockstep_and_centralized(ros_processes, tmp_path, path, 0.08)
    print(f'\nlockstep at robot vs centralized: largest position difference {worst:.3g} m')
    assert worst == 0.0
    metrics = yaml.safe_load((out / 'metrics.json').read_text())
    expected = compute_metrics(central)
    # ... and so does the analysis of the bag, which reads robot_loop/internals too.
    analysed = compute_metrics(analyse_source(out).trace)
    for key in ('lyapunov_final', 'lyapunov_max_increase', 'min_clearance_m'):
        assert metrics[key] == expected[key] == analysed[key], key
    assert metrics['collisions'] == 0


@pytest.mark.live
@pytest.mark.slow
def test_realtime_swap4_runs_20s_safely(ros_processes, tmp_path):
    """Wall-clock timers on this 2-core machine: no collision, every process alive to
    the end, the formation closer at the end than at the start, and the analysis of
    the trial's bag agrees."""
    path = scenario_file(tmp_path, 'swap4_realtime', duration_s=20.0)
    out = tmp_path / 'trial'
    result = ros_processes.run_module(
        'formation_trials.programs.run', str(path), '--out', str(out), '--realtime', '--quiet',
        *SUITE_RATE_BOUND, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'exited' not in result.stderr and 'ended with code' not in result.stderr
    metrics = yaml.safe_load((out / 'metrics.json').read_text())
    assert metrics['collisions'] == 0 and metrics['diverged'] is False
    assert metrics['duration_s'] >= 19.0
    samples = read_samples_csv(out / 'samples.csv')
    start = max(math.hypot(s['x'][0] - s['x_ref'][0], s['y'][0] - s['y_ref'][0]) for s in samples.values())
    end = max(math.hypot(s['x'][-1] - s['x_ref'][-1], s['y'][-1] - s['y_ref'][-1]) for s in samples.values())
    print(f'\nrealtime: largest tracking error {start:.2f} m at the start, {end:.2f} m at 20 s')
    assert end < start
    # The bag's odometry, stamped with ROS time, is read on the trial's time from the
    # start instant the bag holds: its analysis agrees with the runner's. Each files
    # the latest state at each period of its own receive time, and on a busy machine
    # the two receive times of one state differ by periods: 1.4 cm and 4.8 cm apart
    # were seen (2026-12-24); a wrong time origin would be metres.
    analysed = compute_metrics(analyse_source(out).trace)
    assert analysed['min_clearance_m'] == pytest.approx(metrics['min_clearance_m'], abs=0.1)
    assert analysed['duration_s'] >= 19.0


@pytest.mark.parametrize('name, seconds', [
    ('swap4_realtime', 15.0),
    pytest.param('sparse5_circle', 12.0, marks=pytest.mark.slow)])
@pytest.mark.live
def test_realtime_robot_loop_with_prediction_is_safe_beside_a_busy_process(
        ros_processes, tmp_path, name, seconds):
    """Live, every node its own process, the paper's gains at 50 Hz, the torque loop
    beside the robot and neighbours predicted, with a process spinning on a core
    beside the trial: no collision and no divergence over the crossing of swap4 and
    the sparse five robots coming into range (the close passes at t = 6.5-7.5 s)."""
    path = scenario_file(tmp_path, name, duration_s=seconds, control_period_s=0.02,
                         torque_loop={'at': 'robot', 'period_s': 0.001},
                         neighbour_prediction=True)
    out = tmp_path / 'trial'
    busy = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    try:
        result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out', str(out),
                                          '--realtime', '--quiet', '--no-bag', timeout=300)
    finally:
        busy.kill()
        busy.wait()
    metrics = yaml.safe_load((out / 'metrics.json').read_text())
    rates = metrics['timing']['control_rate_hz'].values()
    print(f"\n{name} live beside a busy process: exit {result.returncode}, min clearance "
          f"{metrics.get('min_clearance_m')} m, control rate {min(rates):.1f}-{max(rates):.1f} Hz")
    assert metrics.get('collisions', 0) == 0 and not metrics.get('diverged')
    # Safe either way: a machine that could not keep the rate is stopped and says so
    # (exit 4, issue 24), and so is a robot whose neighbour states came too old for
    # its own proximity stop or for the collision monitor (exit 1, each stop said) ...
    if result.returncode == EXIT_STARVED:
        assert 'could not keep real time' in result.stderr
        return
    if result.returncode == EXIT_UNSAFE:
        stops = [line for line in result.stderr.splitlines() if line.startswith('trial: STOP ')]
        assert stops and 'DIVERGED' not in result.stderr and 'COLLISION' not in result.stderr, \
            result.stderr[-3000:]
        return
    # ... and under heavy load a node may not stop within the runner's grace after
    # SIGINT (exit 3, "not stopped ... killed"): that is the shutdown, not the trial.
    assert result.returncode == 0 or (result.returncode == 3 and 'not stopped' in result.stderr
                                      and 'exited with' not in result.stderr), \
        result.stderr[-3000:]
    assert 'WARNING' not in result.stderr
    assert metrics['duration_s'] >= seconds - 1.0


def trial_processes(marker):
    """PIDs of processes whose command line names ``marker`` (the trial's own path)."""
    out = subprocess.run(['pgrep', '-f', marker], capture_output=True, text=True, check=False)
    return [int(pid) for pid in out.stdout.split()]


@pytest.mark.parametrize('how', ['SIGINT', 'SIGKILL'])
def test_interrupted_runner_leaves_no_process_behind(ros_domain, tmp_path, how):
    """Interrupted (SIGINT) or killed (SIGKILL), the runner takes every node with it."""
    path = scenario_file(tmp_path, 'swap4', duration_s=60.0)
    out = tmp_path / 'trial'
    runner = subprocess.Popen([sys.executable, '-m', 'formation_trials.programs.run', str(path),
                               '--out', str(out), '--quiet'],
                              env={**os.environ, **UDP_ONLY} if how == 'SIGKILL' else None,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    params = str(out / 'params.yaml')
    try:
        deadline = time.monotonic() + 60
        while len(trial_processes(params)) < 11 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert len(trial_processes(params)) == 11
        time.sleep(3.0)   # well into the trial
        runner.send_signal(getattr(signal, how))
        runner.wait(timeout=60)
        deadline = time.monotonic() + 20
        while trial_processes(params) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert trial_processes(params) == []
        if how == 'SIGINT':
            assert runner.returncode == 130
            assert 'interrupted' in runner.stderr.read()
    finally:
        for pid in trial_processes(params):
            os.kill(pid, signal.SIGKILL)
        if runner.poll() is None:
            runner.kill()


def test_controller_refuses_bad_input_counts_it_and_never_commands_nan(ros_processes, ros_node,
                                                                       tmp_path):
    """NaN, infinity, a reference speed that is not > 0, a relayed broadcast with a
    NaN and out-of-order stamps are refused and counted on /diagnostics; a state that makes the law overflow is
    braked from; every command stays finite."""
    node, executor = ros_node
    scenario = start_robot_1(ros_processes, tmp_path)
    commands, diagnostics = [], []
    node.create_subscription(JointState, '/robot_1/cmd_wheel_torque', commands.append, EXCHANGE_QOS)
    node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, DIAGNOSTICS_LISTEN_QOS)
    odom = node.create_publisher(Odometry, '/robot_1/odom', EXCHANGE_QOS)
    reference = node.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    casts = node.create_publisher(NeighbourBroadcasts, '/robot_1/radio/neighbour_broadcasts',
                                  EXCHANGE_QOS)
    fqn = ['/robot_1/formation_controller']
    change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, Transition.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, ['/robot_1/odom', '/reference',
                                                 '/robot_1/radio/neighbour_broadcasts'])
    time.sleep(0.5)
    spec = scenario.robot(1)

    def good_step(k):
        t = 0.02 * k
        reference.publish(reference_to_msg(scenario.reference.sample(t)))
        spin_until(executor, lambda: False, 0.02)
        odom.publish(odometry(t, '/robot_1', *spec.initial_pose, 0.0, 0.0))
        spin_until(executor, lambda: False, 0.02)

    for k in range(1, 6):
        good_step(k)
    assert spin_until(executor, lambda: len(commands) >= 3, 5.0)

    bad_reference = reference_to_msg(scenario.reference.sample(0.2))
    bad_reference.velocity.x = float('nan')
    # Realtime, the controller keeps only the newest reference and own state unread
    # (a queue of one): each bad one must be taken before the next comes.
    reference.publish(bad_reference)
    spin_until(executor, lambda: False, 0.2)
    standing = reference_to_msg(scenario.reference.sample(0.2))
    standing.speed_mps = 0.0
    reference.publish(standing)
    odom.publish(odometry(0.2, '/robot_1', float('inf'), 0.0, 0.0, 0.0, 0.0))
    spin_until(executor, lambda: False, 0.2)
    odom.publish(odometry(0.01, '/robot_1', *spec.initial_pose, 0.0, 0.0))   # older than 0.1 s
    casts.publish(codecs.neighbour_broadcasts_msg([codecs.broadcast_msg(
        0.2, RobotState(1.0, float('nan'), 0.0, 0.0, 0.0), (0.0, 0.0), terms_of(2))]))
    for k in range(6, 10):
        good_step(k)
    # Finite but absurd: the law's torques overflow. Not sent, and the estimate is kept,
    # so the law runs again on the next good state.
    reference.publish(reference_to_msg(scenario.reference.sample(0.2)))
    spin_until(executor, lambda: False, 0.02)
    odom.publish(odometry(0.2, '/robot_1', *spec.initial_pose, 1e300, 0.0))
    spin_until(executor, lambda: False, 0.2)
    before = len(commands)
    for k in range(11, 14):
        good_step(k)
    assert spin_until(executor, lambda: len(commands) > before + 1, 5.0)
    assert any(tau != 0.0 for tau in commands[-1].effort)

    def counts():
        return refusals(diagnostics, '/robot_1/formation_controller')
    expected = {'rejected /reference': 2, 'rejected odom': 2, 'rejected radio/neighbour_broadcasts': 1}
    assert spin_until(executor, lambda: counts() == expected, 5.0), counts()
    assert latest_status(diagnostics, '/robot_1/formation_controller').level == DiagnosticStatus.WARN
    assert commands and all(math.isfinite(tau) for cmd in commands for tau in cmd.effort)


def test_lockstep_controller_keeps_the_first_of_two_references_and_names_the_second_publisher(
        ros_processes, ros_node, tmp_path):
    """Two publishers on /reference, each with a sample for period 0 (the second 100 m
    off): the controller's law uses the first, refuses the second and counts it, and
    reports the second publisher by its node name on /diagnostics."""
    node, executor = ros_node
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4.yaml')
    params = tmp_path / 'params.yaml'
    write_params_file(scenario, params, mode='lockstep')
    ros_processes.start('formation_controller', 'formation_controller', '-r', '__ns:=/robot_1',
                        '--params-file', str(params))
    # The trusted publisher bears the reference generator's name; the other one is
    # the stranger.
    generator = rclpy.create_node('reference_generator', context=node.context)
    stranger = rclpy.create_node('stranger', context=node.context)
    broadcasts, diagnostics = [], []
    node.create_subscription(Broadcast, '/robot_1/radio/broadcast', broadcasts.append,
                             EXCHANGE_QOS)
    node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, DIAGNOSTICS_LISTEN_QOS)
    reference = generator.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    spoof = stranger.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    fqn = ['/robot_1/formation_controller']
    change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, Transition.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, ['/reference'])
    spin_until(executor, lambda: False, 0.5)
    sample = scenario.reference.sample(0.0)
    reference.publish(reference_to_msg(sample))
    spin_until(executor, lambda: False, 0.3)
    spoof.publish(reference_to_msg(dataclasses.replace(sample, x=sample.x + 100.0)))
    spin_until(executor, lambda: False, 0.3)
    spec = scenario.robot(1)
    node.create_publisher(Odometry, '/robot_1/odom', EXCHANGE_QOS).publish(
        odometry(0.0, '/robot_1', *spec.initial_pose, 0.0, 0.0))
    # Round 1 of period 0: nobody heard (the controller then runs phase 1 and broadcasts).
    node.create_publisher(NeighbourStates, '/robot_1/radio/neighbour_states',
                          EXCHANGE_QOS).publish(codecs.neighbour_states_msg([]))
    assert spin_until(executor, lambda: broadcasts, 5.0)
    assert broadcasts[0].x_ref_m == sample.x + spec.offset[0]

    def values():
        status = latest_status(diagnostics, '/robot_1/formation_controller')
        return {} if status is None else {kv.key: kv.value for kv in status.values}
    assert spin_until(executor, lambda: 'second publisher /reference' in values(), 5.0), values()
    assert values()['rejected /reference'] == '1'
    assert values()['second publisher /reference'] == '/stranger'
    assert latest_status(diagnostics, '/robot_1/formation_controller').level == DiagnosticStatus.WARN


def realtime_controller_of_robot_1(ros_processes, ros_node, tmp_path, override):
    """Robot 1's realtime single-rate controller (swap4_realtime_workaround, one
    parameter ``override``),
    active, with the test's publishers of its odometry and the reference; returns
    ``(executor, scenario, commands, odom, reference)``, ``commands`` filling with
    ``(time.monotonic(), efforts)``."""
    node, executor = ros_node
    scenario = start_robot_1(ros_processes, tmp_path, '-p', override)
    commands = []
    node.create_subscription(JointState, '/robot_1/cmd_wheel_torque',
                             lambda msg: commands.append((time.monotonic(), tuple(msg.effort))),
                             EXCHANGE_QOS)
    odom = node.create_publisher(Odometry, '/robot_1/odom', EXCHANGE_QOS)
    reference = node.create_publisher(ReferenceSample, '/reference', EXCHANGE_QOS)
    fqn = ['/robot_1/formation_controller']
    change_states(node, executor, fqn, Transition.TRANSITION_CONFIGURE)
    change_states(node, executor, fqn, Transition.TRANSITION_ACTIVATE)
    assert wait_for_subscribers(node, executor, ['/robot_1/odom', '/reference'])
    time.sleep(0.5)
    return executor, scenario, commands, odom, reference


@pytest.mark.live
def test_stale_reference_stops_the_robot_and_fresh_one_resumes(ros_processes, ros_node, tmp_path):
    """Realtime: once the reference is older than reference_timeout_s the controller
    commands the torques that bring v and w to zero; it resumes when it returns."""
    executor, scenario, commands, odom, reference = realtime_controller_of_robot_1(
        ros_processes, ros_node, tmp_path, 'reference_timeout_s:=0.1')
    spec = scenario.robot(1)
    v, w = 0.5, 0.2
    gains, r, b = scenario.controller, spec.physical.r, spec.physical.b
    stop = ((-gains.L_diag[0] * v + b * -gains.L_diag[1] * w) / r,
            (-gains.L_diag[0] * v - b * -gains.L_diag[1] * w) / r)

    def run(seconds, with_reference, start_k):
        for k in range(start_k, start_k + round(seconds / 0.02)):
            if with_reference:
                reference.publish(reference_to_msg(scenario.reference.sample(0.02 * k)))
            odom.publish(odometry(0.02 * k, '/robot_1', *spec.initial_pose, v, w))
            spin_until(executor, lambda: False, 0.02)
        return start_k + round(seconds / 0.02)

    k = run(1.0, True, 1)
    assert commands and commands[-1][1] != pytest.approx(stop)
    fault = time.monotonic()
    k = run(1.0, False, k)
    stopped = [t for t, effort in commands if t > fault and effort == pytest.approx(stop)]
    assert stopped, 'no stopping command after the reference went stale'
    print(f'\nstale reference: stopping torques {stopped[0] - fault:.3f} s after the last reference '
          f'(timeout 0.1 s)')
    assert commands[-1][1] == pytest.approx(stop)
    resumed = time.monotonic()
    run(0.5, True, k)
    assert any(t > resumed and effort != pytest.approx(stop) for t, effort in commands)


@pytest.mark.live
def test_stale_own_state_gives_zero_torque_and_fresh_one_resumes(ros_processes, ros_node,
                                                                  tmp_path):
    """Realtime: once its own state is older than state_timeout_s the controller has
    nothing to brake with and commands zero torque; it resumes with the next state."""
    executor, scenario, commands, odom, reference = realtime_controller_of_robot_1(
        ros_processes, ros_node, tmp_path, 'state_timeout_s:=0.1')
    spec = scenario.robot(1)

    def run(seconds, with_state, start_k):
        for k in range(start_k, start_k + round(seconds / 0.02)):
            reference.publish(reference_to_msg(scenario.reference.sample(0.02 * k)))
            if with_state:
                odom.publish(odometry(0.02 * k, '/robot_1', *spec.initial_pose, 0.5, 0.2))
            spin_until(executor, lambda: False, 0.02)
        return start_k + round(seconds / 0.02)

    k = run(1.0, True, 1)
    assert commands and commands[-1][1] != (0.0, 0.0)
    fault = time.monotonic()
    k = run(1.0, False, k)
    zero = [t for t, effort in commands if t > fault and effort == (0.0, 0.0)]
    assert zero, 'no zero-torque command after the own state went stale'
    print(f'\nstale own state: zero torque {zero[0] - fault:.3f} s after the last state '
          f'(timeout 0.1 s)')
    assert commands[-1][1] == (0.0, 0.0)
    resumed = time.monotonic()
    run(0.5, True, k)
    assert any(t > resumed and effort != (0.0, 0.0) for t, effort in commands)


def test_set_parameters_refuses_bad_values_with_a_reason_and_changes_nothing(
        ros_processes, ros_node, tmp_path):
    """Read-only structure, a wrong type, a value out of range and zero for a strictly
    positive timeout are each refused with a reason; a good value is taken."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    node, executor = ros_node
    start_robot_1(ros_processes, tmp_path)
    fqn = '/robot_1/formation_controller'
    change_states(node, executor, [fqn], Transition.TRANSITION_CONFIGURE)
    setter = node.create_client(SetParameters, f'{fqn}/set_parameters')
    getter = node.create_client(GetParameters, f'{fqn}/get_parameters')
    assert setter.wait_for_service(timeout_sec=10.0) and getter.wait_for_service(timeout_sec=10.0)

    def call(client, request):
        future = client.call_async(request)
        assert spin_until(executor, future.done, 10.0)
        return future.result()

    def set_one(name, value):
        if isinstance(value, int):
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        elif isinstance(value, float):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        result = call(setter, SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
        return result.results[0]

    def get(name):
        value = call(getter, GetParameters.Request(names=[name])).values[0]
        return value.double_value if value.type == ParameterType.PARAMETER_DOUBLE else value.integer_value

    refused = {
        ('robot_id', 7): 'read-only',
        ('reference_timeout_s', 'soon'): 'type',
        ('reference_timeout_s', -1.0): 'range',
        ('reference_timeout_s', 0.0): 'must be > 0',
    }
    for (name, value), words in refused.items():
        result = set_one(name, value)
        assert not result.successful, (name, value)
        assert words in result.reason.lower(), result.reason
    assert get('robot_id') == 1 and get('reference_timeout_s') == 0.5
    assert set_one('reference_timeout_s', 0.3).successful
    assert get('reference_timeout_s') == 0.3


def test_runner_passes_sros2_enclaves_to_every_node(tmp_path):
    """With --enclave-prefix, each node starts with --enclave <prefix><its name>, and
    --print-enclaves lists them for `ros2 security create_enclave`."""
    from formation_trials.processes import enclave_path, trial_nodes
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4.yaml')
    nodes = trial_nodes(scenario, 'lockstep')
    command = next(p for p in nodes if p.fqn == '/robot_2/robot_sim').command(
        tmp_path / 'params.yaml', '/formation')
    assert command[-2:] == ['--enclave', '/formation/robot_2/robot_sim']
    assert '--enclave' not in nodes[0].command(tmp_path / 'params.yaml')
    assert enclave_path('/formation/', '/range_relay') == '/formation/range_relay'
    result = subprocess.run([sys.executable, '-m', 'formation_trials.programs.run',
                             str(ROOT / 'scenarios' / 'swap4.yaml'), '--out', str(tmp_path),
                             '--print-enclaves', '--enclave-prefix', '/lab'],
                            capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    listed = result.stdout.split()
    assert listed[0] == '/lab/trial_runner' and '/lab/trial_recorder' in listed
    assert {enclave_path('/lab', p.fqn) for p in nodes} <= set(listed)
    assert len(listed) == 2 + len(nodes)


def clock_status(silent, behind, level=DiagnosticStatus.ERROR, name='/lockstep_clock'):
    return DiagnosticStatus(
        level=level, name=name, message='lockstep stalled at t = 1.000 s: ... /robot_4/robot_sim',
        values=[KeyValue(key=names.STALL_AT_KEY, value='1.000000'),
                KeyValue(key=names.STALL_SILENT_KEY, value=silent),
                KeyValue(key=names.STALL_BEHIND_KEY, value=behind)])


def test_the_runner_blames_the_nodes_the_clock_owners_stall_values_name():
    """Whom a stall report blames comes from the status's values, never its text: the
    silent nodes (whole names), or, with none silent, the first nodes behind."""
    report = stall_report(DiagnosticArray(status=[
        DiagnosticStatus(level=DiagnosticStatus.OK, name='/robot_1/robot_sim', message='ok'),
        clock_status('/robot_2/formation_controller,/range_relay', '/robot_2/robot_sim')]))
    assert report.silent == ('/robot_2/formation_controller', '/range_relay')
    assert report.message.startswith('lockstep stalled at t = 1.000 s')
    assert report.blames(['/robot_2/robot_sim', '/robot_2/formation_controller'])
    assert report.blames(['/range_relay'])
    assert not report.blames(['/robot_2/robot_sim'])     # behind, but silent ones are known
    assert not report.blames(['/robot_4/robot_sim'])     # only in the text
    assert not report.blames(['/robot_2/formation'])
    behind = stall_report(DiagnosticArray(status=[
        clock_status('', '/robot_1/formation_controller or /range_relay (round 1); '
                         '/range_relay or a neighbour of /robot_3 (its broadcasts of round 2)')]))
    assert behind.silent == ()
    assert behind.blames(['/robot_1/formation_controller']) and behind.blames(['/range_relay'])
    assert not behind.blames(['/robot_3/robot_sim']) and not behind.blames(['/robot_1'])
    assert stall_report(DiagnosticArray(status=[
        clock_status('/range_relay', '', level=DiagnosticStatus.WARN),
        clock_status('/range_relay', '', name='/robot_1/robot_sim')])) is None


def node_pid(params, namespace, executable):
    out = subprocess.run(['pgrep', '-a', '-f', params], capture_output=True, text=True, check=False)
    for line in out.stdout.splitlines():
        if f'__ns:={namespace}' in line and f'/{executable} ' in line:
            return int(line.split()[0])
    return None


@pytest.mark.slow
def test_lockstep_watchdog_names_a_node_that_stops_answering(ros_domain, tmp_path):
    """A controller frozen (SIGSTOP) mid-trial: the clock owner's watchdog ends the
    trial and names it; the runner has it print its Python stack, exits 3 and writes
    what it had. The nodes also
    start with SROS2 enclaves here (ignored by this Fast DDS, which has no security)."""
    path = scenario_file(tmp_path, 'swap4', duration_s=60.0)
    out = tmp_path / 'trial'
    log = tmp_path / 'runner.log'
    with open(log, 'w') as stream:
        runner = subprocess.Popen(
            [sys.executable, '-m', 'formation_trials.programs.run', str(path), '--out', str(out),
             '--stall-timeout-s', '3', '--enclave-prefix', '/formation'],
            stdout=stream, stderr=subprocess.STDOUT, text=True)
    params = str(out / 'params.yaml')
    try:
        assert wait_for_line(log, 't =     0.0 s', 90, runner), log.read_text()
        time.sleep(2.0)
        pid = node_pid(params, '/robot_2', 'formation_controller')
        os.kill(pid, signal.SIGSTOP)
        stopped = time.monotonic()
        runner.wait(timeout=120)
        text = log.read_text()
        print(f'\nwatchdog: trial ended {time.monotonic() - stopped:.1f} s after the freeze')
        assert runner.returncode == 3, text
        assert 'lockstep stalled' in text and 'silent' in text
        assert '/robot_2/formation_controller' in text.split('lockstep stalled')[1].splitlines()[0]
        assert (out / 'metrics.json').exists()
        # The silent process was asked for its Python stack before it was stopped.
        stack_log = out / 'logs' / 'robot_2.formation_controller.log'
        assert f'its Python stack is at the end of {stack_log}' in text
        assert 'most recent call first' in stack_log.read_text()
    finally:
        for pid in trial_processes(params):
            os.kill(pid, signal.SIGKILL)
        if runner.poll() is None:
            runner.kill()


@pytest.mark.live
@pytest.mark.slow
def test_realtime_killed_controller_its_robot_stops_and_is_avoided(ros_domain, tmp_path):
    """Realtime: robot 1's controller is killed mid-trial. The runner reports it at
    once and goes on; robot 1's dynamics node brings it to rest (its torque loop
    brakes once the command is stale); the others, which still hear its relayed
    state, never collide with it."""
    path = scenario_file(tmp_path, 'swap4_realtime', duration_s=25.0)
    out = tmp_path / 'trial'
    log = tmp_path / 'runner.log'
    with open(log, 'w') as stream:
        runner = subprocess.Popen(
            [sys.executable, '-m', 'formation_trials.programs.run', str(path), '--out', str(out),
             '--realtime', *SUITE_RATE_BOUND], env={**os.environ, **UDP_ONLY},
            stdout=stream, stderr=subprocess.STDOUT, text=True)
    params = str(out / 'params.yaml')
    try:
        assert wait_for_line(log, 't =    10.0 s', 120, runner), log.read_text()
        os.kill(node_pid(params, '/robot_1', 'formation_controller'), signal.SIGKILL)
        killed_wall = time.monotonic()
        assert wait_for_line(log, 'process /robot_1/formation_controller exited with code -9', 5)
        print(f'\nkilled controller reported within {time.monotonic() - killed_wall:.2f} s')
        runner.wait(timeout=180)
        text = log.read_text()
        assert runner.returncode == 3, text
        assert 'goes on without it' in text and 'ran to its end' in text
        metrics = yaml.safe_load((out / 'metrics.json').read_text())
        assert metrics['duration_s'] >= 24.0 and metrics['diverged'] is False, text
        assert metrics['collisions'] == 0
        samples = read_samples_csv(out / 'samples.csv')
        dead = samples[1]
        late = dead['t'] >= 15.0
        assert np.all(np.abs(dead['v'][late]) < 0.05), 'robot 1 did not come to rest'
        for rid in (2, 3, 4):
            gap = np.hypot(samples[rid]['x'] - dead['x'], samples[rid]['y'] - dead['y']) - 2.0
            print(f'robot {rid}: closest to the dead robot {gap.min():.2f} m')
            assert gap.min() > 0.0
        provenance = yaml.safe_load((out / 'provenance.json').read_text())
        assert provenance['died'] == ['/robot_1/formation_controller']
    finally:
        for pid in trial_processes(params):
            os.kill(pid, signal.SIGKILL)
        if runner.poll() is None:
            runner.kill()
