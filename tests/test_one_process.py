"""Many robots' nodes in one process (``trial_container``): the same topics and the
same lockstep result as the centralized simulation; and the 32-robot scenario."""

import argparse

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter

from formation_trials.container import TRIAL_NODES, make_nodes, robot_id_list
from reference_generator.node import ReferenceGeneratorNode
from formation_lab.metrics import compute_metrics
from formation_trials.params import write_params_file
from formation_trials.processes import trial_nodes
from formation_lab.scenario import load_scenario
from formation_lab.fast_engine import simulate_fast
from formation_lab.simulation import simulate
from trial_checks import ROOT, largest_difference, scenario_file


def test_process_layouts_host_every_node_once():
    scenario = load_scenario(ROOT / 'scenarios' / 'wedge8_figure_eight.yaml')
    per_node = trial_nodes(scenario, 'lockstep')
    everything = sorted(fqn for proc in per_node for _, fqn in proc.hosted)
    assert len(per_node) == len(everything) == 19
    for layout, count in (('one', 1), (3, 3 + 3), (8, 1 + 3)):
        procs = trial_nodes(scenario, 'lockstep', layout)
        assert len(procs) == count
        assert sorted(fqn for proc in procs for _, fqn in proc.hosted) == everything
    elsewhere = trial_nodes(scenario, 'lockstep', 2, remote_robots=[5, 6, 7, 8])
    assert sorted(fqn for proc in elsewhere for _, fqn in proc.hosted) == [
        fqn for fqn in everything if not fqn.startswith(('/robot_5/', '/robot_6/', '/robot_7/',
                                                         '/robot_8/'))]
    realtime = trial_nodes(scenario, 'realtime', 'one')
    assert '/lockstep_clock' not in [fqn for _, fqn in realtime[0].hosted]
    with pytest.raises(ValueError):
        trial_nodes(scenario, 'lockstep', 0)


def test_robot_id_lists_and_ranges():
    assert robot_id_list('1-4,7') == [1, 2, 3, 4, 7]
    assert robot_id_list('12') == [12]
    for bad in ('1-', '-3', 'a', '1,1', '1-3,2'):
        with pytest.raises(argparse.ArgumentTypeError):
            robot_id_list(bad)


def test_every_hosted_node_keeps_its_status_timer(ros_domain):
    """Each node says its matched inputs once a second, which the runner waits on: the
    reference generator once replaced rclpy's own timer list (``Node._timers``), so
    its status timer never ran and, configured before the clock, it said /clock=0
    until activated (a one-process trial waited the whole matching time)."""
    def ticks(node):
        return any(timer.callback == node._status_tick for timer in node.timers)
    rclpy.init()
    try:
        nodes = make_nodes([1], list(TRIAL_NODES))
        realtime = ReferenceGeneratorNode(parameter_overrides=[
            Parameter('mode', value='realtime'), Parameter('trajectory.type', value='circle'),
            Parameter('trajectory.center_m', value=[0.0, 0.0]),
            Parameter('trajectory.radius_m', value=15.0),
            Parameter('trajectory.speed_mps', value=0.5)])
        nodes.append(realtime)
        assert [node.get_fully_qualified_name() for node in nodes if not ticks(node)] == []
        # Its realtime timers come and go with activation; the status timer stays.
        for transition in (realtime.trigger_configure, realtime.trigger_activate,
                           realtime.trigger_deactivate):
            assert transition() == TransitionCallbackReturn.SUCCESS, transition.__name__
            assert ticks(realtime), transition.__name__
        for node in nodes:
            node.destroy_node()
    finally:
        rclpy.shutdown()


def test_robots_grouped_three_per_process_equal_the_centralized_simulation(ros_processes, tmp_path):
    """Containers of 3, 3 and 2 robots beside the reference, relay and clock processes."""
    path = scenario_file(tmp_path, 'wedge8_figure_eight', duration_s=2.0)
    out = tmp_path / 'trial'
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out', str(out),
                                      '--quiet', '--no-bag', '--processes', '3', timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert '6 processes' in result.stderr
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) <= 1e-6


def test_one_process_lockstep_8_robots_equals_centralized_simulation(ros_processes, tmp_path):
    """Every node of an 8-robot trial in one process, 8 s (the layout is what is
    tested; the law's equality over long runs is the per-node tests'): every position
    at every sample within 1e-6 m of the centralized simulation (measured: 0.0)."""
    path = scenario_file(tmp_path, 'wedge8_figure_eight', duration_s=8.0)
    out = tmp_path / 'trial'
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out', str(out),
                                      '--quiet', '--no-bag', '--processes', 'one', timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    assert '1 processes' in result.stderr
    worst = largest_difference(out, simulate(load_scenario(path)), tmp_path)
    print(f'\none process, 8 robots, 8 s: largest position difference {worst:.3g} m')
    assert worst <= 1e-6
    provenance = yaml.safe_load((out / 'provenance.json').read_text())
    assert provenance['process_layout'] == 'one' and provenance['processes'] == 1


def test_robots_started_elsewhere_join_the_trial(ros_processes, tmp_path):
    """As on a second machine: robots 5-8 in a trial_container started by hand with
    the params file of the scenario; the runner waits for them, drives and records
    them, and the result still equals the centralized simulation."""
    path = scenario_file(tmp_path, 'wedge8_figure_eight', duration_s=2.0)
    params = tmp_path / 'params.yaml'
    write_params_file(load_scenario(path), params, 'lockstep')
    remote = ros_processes.start('formation_trials', 'trial_container', '--params-file',
                                 str(params), '--', '--robots', '5,6,7,8')
    out = tmp_path / 'trial'
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out', str(out),
                                      '--quiet', '--processes', 'one', '--remote-robots', '5,6,7,8',
                                      timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'robots [5, 6, 7, 8] run elsewhere' in result.stderr
    assert remote.poll() is None   # the runner leaves it alone
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) <= 1e-6


@pytest.mark.slow
def test_grid32_centralized_run_has_no_collision():
    """The shipped 32-robot scenario over its 60 s: no collision, no divergence, and
    the formation much closer to its slots at the end than at the start."""
    # On the fast engine: the reference engine's trace bit for bit, in a tenth of the time.
    trace = simulate_fast(load_scenario(ROOT / 'scenarios' / 'grid32_circle.yaml'))
    metrics = compute_metrics(trace)
    start = np.max(np.hypot(trace.x[0] - trace.x_ref[0], trace.y[0] - trace.y_ref[0]))
    print(f'\ngrid32: min clearance {metrics["min_clearance_m"]:.3f} m, largest tracking error '
          f'{start:.3f} m at the start, {metrics["final_position_error_m"]:.3f} m at the end')
    assert len(trace.robot_ids) == 32 and metrics['duration_s'] >= 60.0
    assert metrics['diverged'] is False
    assert metrics['collisions'] == 0
    assert metrics['final_position_error_m'] < 0.2 < start
