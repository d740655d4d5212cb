"""The lifecycle manager node in real processes: the nodes of a lockstep trial
started as the runner starts them (one ``trial_container``, the params file the
runner writes) but brought up by the manager's services instead of the runner's
client; failures named; bad parameters refused; pause, resume and reset."""

import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.srv import GetState
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from formation_interfaces.srv import ManageTrial

from formation_common import names
from formation_common.qos import EXCHANGE_QOS
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_trials.container import container_arguments
from formation_trials.params import managed_nodes, node_params, write_params_file
from formation_trials.processes import trial_nodes
from trial_checks import DIAGNOSTICS_LISTEN_QOS, ROOT, short_scenario, spin_until

MANAGER = '/' + names.LIFECYCLE_MANAGER_NODE
TRIAL_WIDE = ('reference_generator', 'range_relay', 'lockstep_clock')


def _stamp_s(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


class TrialWatch:
    """What the test hears of a lockstep trial: ``/clock``, every robot's odometry by
    period, and the manager's status on ``/diagnostics``."""

    def __init__(self, node, scenario):
        self.scenario = scenario
        self.clock = None
        self.ticks = 0
        self.odom = {}
        self.status = None
        node.create_subscription(Clock, names.CLOCK.name, self._on_clock, EXCHANGE_QOS)
        for spec in scenario.robots:
            node.create_subscription(
                Odometry, names.robot_topic(spec.id, names.ODOM),
                lambda msg, rid=spec.id: self._on_odom(rid, msg), EXCHANGE_QOS)
        node.create_subscription(DiagnosticArray, names.DIAGNOSTICS.name, self._on_diagnostics,
                                 DIAGNOSTICS_LISTEN_QOS)

    def _on_clock(self, msg):
        self.clock = _stamp_s(msg.clock)
        self.ticks += 1

    def _on_odom(self, rid, msg):
        k = round(_stamp_s(msg.header.stamp) / self.scenario.control_period_s)
        self.odom[rid, k] = (msg.pose.pose.position.x, msg.pose.pose.position.y)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name == MANAGER:
                self.status = status

    def finished(self):
        """Whether every robot's state of the last period is in."""
        return all((spec.id, self.scenario.n_periods) in self.odom for spec in self.scenario.robots)

    def final_positions(self):
        return {spec.id: self.odom[spec.id, self.scenario.n_periods]
                for spec in self.scenario.robots}


def lockstep_trial(tmp_path, relay=None, duration_s=1.0):
    """``(scenario, params file)``: swap4 for ``duration_s`` at 20 ms, lockstep, no monitor."""
    scenario = load_scenario(short_scenario(tmp_path, duration_s))
    params = tmp_path / 'params.yaml'
    write_params_file(scenario, params, 'lockstep', relay)
    return scenario, params


def start_container(ros_processes, params, robot_ids, trial_wide=TRIAL_WIDE):
    """A ``trial_container`` of those nodes, as the runner starts it (``--processes``)."""
    return ros_processes.start('formation_trials', 'trial_container', '--params-file',
                               str(params), '--', *container_arguments(robot_ids, trial_wide))


def start_manager(ros_processes, params, *parameters):
    """The lifecycle manager with ``params`` and ``-p`` overrides ``name:=value``."""
    extra = [arg for value in parameters for arg in ('-p', value)]
    return ros_processes.start('formation_trials', 'lifecycle_manager', '--params-file',
                               str(params), *extra)


def call(node, executor, command, timeout=90.0):
    """``(success, message)`` of the manager's ``manage_trial`` for ``command``
    (``'startup'``, ..., ``'is_active'``: a constant of ManageTrial, by its name)."""
    client = node.create_client(ManageTrial, f'{MANAGER}/manage_trial')
    try:
        assert client.wait_for_service(timeout_sec=20.0), f'no {MANAGER}/manage_trial'
        code = command if isinstance(command, int) else getattr(
            ManageTrial.Request, command.upper())
        future = client.call_async(ManageTrial.Request(command=code))
        executor.spin_until_future_complete(future, timeout_sec=timeout)
        assert future.done(), f'{command}: no answer within {timeout} s'
        return future.result().success, future.result().message
    finally:
        node.destroy_client(client)


def assert_equals_centralized(scenario, positions):
    trace = simulate(scenario)
    for column, spec in enumerate(scenario.robots):
        x, y = positions[spec.id]
        assert math.hypot(x - trace.x[-1, column], y - trace.y[-1, column]) <= 1e-6, spec.id


@pytest.mark.parametrize('mode, monitor', [('lockstep', False), ('realtime', True),
                                           ('lockstep', True), ('realtime', False)])
def test_the_params_file_names_every_node_the_runner_starts(mode, monitor):
    scenario = load_scenario(ROOT / 'scenarios' / 'swap4.yaml')
    started = [fqn for proc in trial_nodes(scenario, mode, monitor=monitor)
               for _, fqn in proc.hosted]
    assert sorted(managed_nodes(scenario, mode, monitor)) == sorted(started)
    manager = node_params(scenario, mode, with_monitor=monitor)[MANAGER]
    assert manager == {'node_names': managed_nodes(scenario, mode, monitor), 'autostart': False}
    # Without a word, the manager manages what the runner starts by default.
    assert node_params(scenario, mode)[MANAGER]['node_names'] == managed_nodes(
        scenario, mode, mode == 'realtime')


def test_startup_runs_a_lockstep_trial_to_its_end_and_shutdown_ends_every_node(
        ros_processes, ros_node, tmp_path):
    """The runner's processes without the runner: the manager's startup brings the
    trial up, it runs to its end and equals the centralized simulation."""
    node, executor = ros_node
    scenario, params = lockstep_trial(tmp_path)
    start_container(ros_processes, params, [1, 2, 3, 4])
    start_manager(ros_processes, params)
    watch = TrialWatch(node, scenario)
    active, message = call(node, executor, 'is_active')
    assert not active and '/lockstep_clock (unconfigured)' in message
    success, message = call(node, executor, 9)
    assert not success and message.startswith('unknown command 9: one of 0 (startup)')
    assert call(node, executor, 'startup') == (
        True, 'startup: configure 11, activate 11; nodes active')
    assert call(node, executor, 'is_active') == (True, 'every node active (11)')
    assert spin_until(executor, watch.finished, 45.0), f'clock at {watch.clock}'
    assert_equals_centralized(scenario, watch.final_positions())
    assert spin_until(executor, lambda: watch.status is not None
                      and watch.status.message.startswith('startup'), 5.0)
    assert watch.status.level == DiagnosticStatus.OK
    assert {v.key: v.value for v in watch.status.values}['state /robot_4/robot_sim'] == 'active'

    assert call(node, executor, 'shutdown') == (
        True, 'shutdown: deactivate 11, shut down 11; nodes finalized')
    active, message = call(node, executor, 'is_active')
    assert not active and '/robot_1/formation_controller (finalized)' in message
    success, message = call(node, executor, 'startup')
    assert not success and 'startup: /reference_generator is finalized' in message
    assert all(proc.poll() is None for proc, _ in ros_processes.procs)


def test_autostart_brings_the_trial_up_without_a_call(ros_processes, ros_node, tmp_path):
    node, executor = ros_node
    scenario, params = lockstep_trial(tmp_path)
    # The manager first: it waits for the nodes' services.
    start_manager(ros_processes, params, 'autostart:=true')
    start_container(ros_processes, params, [1, 2, 3, 4])
    watch = TrialWatch(node, scenario)
    assert spin_until(executor, watch.finished, 50.0), f'clock at {watch.clock}'
    assert_equals_centralized(scenario, watch.final_positions())


def test_a_missing_node_is_named_and_a_second_startup_does_the_rest(ros_processes, ros_node,
                                                                   tmp_path):
    """Robot 2's nodes are not running: startup answers false within its timeout,
    naming the node, and the manager's status on /diagnostics says so. Once they
    run, a second startup brings the trial up, and it equals the centralized
    simulation."""
    node, executor = ros_node
    scenario, params = lockstep_trial(tmp_path)
    start_container(ros_processes, params, [1, 3, 4])
    start_manager(ros_processes, params, 'transition_timeout_s:=3.0')
    watch = TrialWatch(node, scenario)
    assert call(node, executor, 'startup') == (
        False, 'startup: /robot_2/robot_sim could not say its state within 3 s: '
               'no lifecycle service')
    assert spin_until(executor, lambda: watch.status is not None
                      and watch.status.level == DiagnosticStatus.ERROR, 5.0)
    assert watch.status.message.startswith('startup: /robot_2/robot_sim')
    active, message = call(node, executor, 'is_active')
    assert not active and message.startswith('/robot_2/robot_sim could not say its state')

    start_container(ros_processes, params, [2], ())
    # Once robot 2's nodes answer: under load their process took longer to come up
    # than the manager's 3 s per transition, and the startup found no answer.
    for fqn in (names.robot_node(2, names.SIM_NODE), names.robot_node(2, names.CONTROLLER_NODE)):
        client = node.create_client(GetState, f'{fqn}/get_state')
        assert client.wait_for_service(timeout_sec=60.0), fqn
        node.destroy_client(client)
    # A process that has just come up on a busy machine can still miss the manager's
    # 3 s once (seen in the suite: 'no answer'); a later startup then does the rest.
    for _ in range(3):
        answer = call(node, executor, 'startup')
        if answer[0] or 'robot_2' not in answer[1]:
            break
    assert answer[0] and answer[1].endswith('; nodes active'), answer
    assert spin_until(executor, watch.finished, 45.0), f'clock at {watch.clock}'
    assert_equals_centralized(scenario, watch.final_positions())


def test_a_refused_configuration_is_named(ros_processes, ros_node, tmp_path):
    """The relay refuses its parameters: startup answers false naming it and the
    transition; the nodes that were configured stay inactive, the time never starts."""
    node, executor = ros_node
    scenario, params = lockstep_trial(tmp_path)
    start_container(ros_processes, params, [1, 2, 3, 4], ('reference_generator', 'lockstep_clock'))
    # The relay with a radius for one robot of four: it refuses to be configured.
    ros_processes.start('formation_network', 'range_relay', '--params-file', str(params), '-p',
                        'comm_radii_m:=[1.0]')
    start_manager(ros_processes, params, 'transition_timeout_s:=10.0')
    watch = TrialWatch(node, scenario)
    assert call(node, executor, 'startup') == (
        False, 'startup: /range_relay could not configure: refused')
    active, message = call(node, executor, 'is_active')
    assert not active and '/range_relay (unconfigured)' in message
    assert '/robot_1/robot_sim (inactive)' in message
    assert spin_until(executor, lambda: watch.status is not None
                      and watch.status.level == DiagnosticStatus.ERROR, 5.0)
    assert watch.status.message == 'startup: /range_relay could not configure: refused'
    assert watch.ticks == 0   # the trial's time never started


@pytest.mark.parametrize('parameters, fragment', [
    ((), 'node_names'),
    (('node_names:=[robot_1/robot_sim]',), "'robot_1/robot_sim' is not a fully qualified"),
    (('node_names:=[/a, /a]',), '/a is named twice'),
    (('node_names:=5',), 'node_names'),
    (('node_names:=[/a]', 'transition_timeout_s:=-1.0'), 'transition_timeout_s'),
], ids=['none', 'relative', 'twice', 'not a list', 'negative timeout'])
def test_bad_parameters_end_the_manager_with_one_line(ros_processes, tmp_path, parameters,
                                                      fragment):
    empty = tmp_path / 'empty.yaml'
    empty.write_text('{}\n')
    proc = start_manager(ros_processes, empty, *parameters)
    assert proc.wait(30) == 2
    log = ros_processes.procs[-1][1]
    log.flush()
    text = open(log.name).read()
    assert 'lifecycle_manager: ' in text and fragment in text, text


def test_pause_and_resume_a_lockstep_trial_equals_the_unpaused_run(ros_processes, ros_node,
                                                                   tmp_path):
    """Pause at t >= 0.4 s: once what was sent before the pause has arrived, /clock
    stays where it is for 2 s; resumed, the trial
    reaches its end equal to the centralized simulation. The trial is 20 s long (1000
    periods, about 5 s of lockstep here): a 1 s one, and once a 4 s one, ended before
    the pause took effect."""
    node, executor = ros_node
    scenario, params = lockstep_trial(tmp_path, duration_s=20.0)
    start_container(ros_processes, params, [1, 2, 3, 4])
    start_manager(ros_processes, params)
    watch = TrialWatch(node, scenario)
    assert call(node, executor, 'startup')[0]
    assert spin_until(executor, lambda: (watch.clock or 0.0) >= 0.4, 30.0)
    assert call(node, executor, 'pause') == (True, 'pause: deactivate 1; nodes mixed')
    assert not watch.finished()
    # /clock messages sent before the pause took effect may still be on their way.
    spin_until(executor, lambda: False, 1.0)
    paused_at = watch.clock
    spin_until(executor, lambda: False, 2.0)
    assert watch.clock == paused_at
    ticks = watch.ticks
    assert call(node, executor, 'resume') == (True, 'resume: activate 1; nodes active')
    # Resumed where it paused, not from t = 0 (which would then stall).
    assert spin_until(executor, lambda: watch.ticks > ticks, 10.0)
    assert watch.clock >= paused_at
    assert spin_until(executor, watch.finished, 45.0), f'clock at {watch.clock}'
    assert_equals_centralized(scenario, watch.final_positions())


def test_reset_then_startup_runs_a_second_trial_equal_to_the_first(ros_processes, ros_node,
                                                                   tmp_path):
    node, executor = ros_node
    scenario, params = lockstep_trial(tmp_path)
    start_container(ros_processes, params, [1, 2, 3, 4])
    start_manager(ros_processes, params)
    watch = TrialWatch(node, scenario)
    assert call(node, executor, 'startup')[0]
    assert spin_until(executor, watch.finished, 45.0)
    first = watch.final_positions()
    assert call(node, executor, 'reset') == (
        True, 'reset: deactivate 11, clean up 11; nodes unconfigured')
    watch.odom.clear()
    assert call(node, executor, 'startup') == (
        True, 'startup: configure 11, activate 11; nodes active')
    assert spin_until(executor, watch.finished, 45.0), f'clock at {watch.clock}'
    assert watch.final_positions() == first
