"""Closed-loop behaviour of the centralized simulation: the Lyapunov function of the
paper, collision avoidance, convergence, divergence detection, commands a robot
refuses. The simulate program's tests are in test_simulate.py."""

import json

import numpy as np
import pytest

from formation_lab.metrics import compute_metrics
from formation_loops.torque_loop import SET_POINT_BOUNDS
from formation_lab.scenario import load_scenario, parse_scenario
from formation_lab.fast_engine import simulate_fast
from formation_lab.simulation import make_radio, simulate
from robot_sim_node.physics import RobotPhysics
from trial_checks import ROOT, scenario_data

SCENARIOS = ROOT / 'scenarios'


def run(data):
    return simulate(parse_scenario(data))


def run_long(data, delay_s=0.0, loss=0.0, seed=0):
    """A long run, on the fast engine: the reference engine's trace bit for bit
    (tests/test_fast_engine.py), in a tenth of the time."""
    return simulate_fast(parse_scenario(data), delay_s, loss, seed)


@pytest.mark.slow
def test_swap4_lyapunov_never_rises_at_1ms():
    """phi_II of (37) with the true Theta, over the close interaction and the dwell."""
    data = scenario_data('swap4')
    data.update(control_period_s=0.001, duration_s=30.0)
    trace = run_long(data)
    assert trace.diverged is None and trace.lyapunov_applies
    rises = np.diff(trace.lyapunov)
    print(f'\n1 ms: phi_II(0) = {trace.lyapunov[0]:.6g}, largest rise {rises.max():.3g} '
          f'({rises.max() / trace.lyapunov[0]:.3g} of phi_II(0)), '
          f'phi_II(30 s) = {trace.lyapunov[-1]:.6g}')
    assert rises.max() <= 1e-6 * trace.lyapunov[0]
    # It does real work: the potential dissipates, not merely stays put.
    assert trace.lyapunov[-1] < 0.5 * trace.lyapunov[0]


@pytest.mark.slow
def test_swap4_swaps_without_collision_and_converges():
    trace = run_long(scenario_data('swap4'))
    metrics = compute_metrics(trace)
    print(f'\n10 ms: largest rise of phi_II {metrics["lyapunov_max_increase"]:.4g} '
          f'({metrics["lyapunov_max_increase_relative"]:.3g} of phi_II(0)); '
          f'min clearance {metrics["min_clearance_m"]:.3f} m; '
          f'convergence {metrics["convergence_time_s"]} s')
    assert metrics['diverged'] is False
    assert metrics['collisions'] == 0
    assert metrics['min_clearance_m'] > 0.5
    assert metrics['final_position_error_m'] < 0.1
    assert metrics['final_heading_error_rad'] < 0.05
    assert metrics['convergence_time_s'] is not None
    # They really did swap: every robot ends in its own slot, which is where the
    # diagonally opposite robot started.
    start = np.column_stack([trace.x[0], trace.y[0]])
    end_error = np.hypot(trace.x[-1] - trace.x_ref[-1], trace.y[-1] - trace.y_ref[-1])
    assert np.all(end_error < 0.1)
    slots0 = np.column_stack([trace.x_ref[0], trace.y_ref[0]])
    assert np.allclose(slots0, start[[2, 3, 0, 1]])


@pytest.mark.slow
@pytest.mark.parametrize('name', ['line6_sine', 'wedge8_figure_eight'])
def test_shipped_scenarios_converge_without_collision(name):
    trace = run_long(scenario_data(name))
    metrics = compute_metrics(trace)
    print(f'\n{name}: min clearance {metrics["min_clearance_m"]:.3f} m, final error '
          f'{metrics["final_position_error_m"]:.3g} m, convergence {metrics["convergence_time_s"]} s')
    assert metrics['diverged'] is False
    assert metrics['collisions'] == 0
    assert metrics['final_position_error_m'] < 0.1
    assert metrics['final_heading_error_rad'] < 0.05


def test_swap4_with_lossy_delayed_radio_never_collides_and_converges():
    """10 % loss per link and period, 5 periods (50 ms) of delay, seeded: the issue's
    case, deterministic, thanks to the neighbour memory."""
    trace = run_long(scenario_data('swap4'), 0.05, 0.1, 1)
    metrics = compute_metrics(trace)
    print(f"\nlossy swap4: min clearance {metrics['min_clearance_m']:.3f} m, "
          f"converged at {metrics['convergence_time_s']} s")
    assert trace.diverged is None and metrics['collisions'] == 0
    assert metrics['min_clearance_m'] > 1.0
    assert metrics['convergence_time_s'] is not None


def test_lossy_radio_without_memory_diverges():
    """Why the memory is there: with it all but off, a lost message switches a
    potential off for a period and the same trial diverges within seconds."""
    data = scenario_data('swap4')
    data.update(neighbour_hold_s=1e-9, duration_s=10.0)
    scenario = parse_scenario(data)
    trace = simulate(scenario, radio=make_radio(scenario, delay_s=0.05, loss_probability=0.1,
                                                seed=1))
    assert trace.diverged is not None


def test_wedge8_mismatch_flags_lyapunov():
    data = scenario_data('wedge8_figure_eight')
    data['duration_s'] = 1.0
    trace = run(data)
    assert trace.lyapunov_applies is False
    # Robots 2, 5, 7 have d11 != d22: their true Theta uses the diagonal of B^-1 D B.
    col = trace.robot_ids.index(2)
    assert trace.theta_true[col][1] == trace.theta_true[col][4] == pytest.approx(4.0)


def test_runs_are_bit_for_bit_repeatable():
    data = scenario_data('swap4')
    data['duration_s'] = 3.0
    first, second = run(data), run(data)
    for name in ('x', 'y', 'yaw', 'v', 'w', 'phi_e', 'theta_hat', 'torque', 'lyapunov'):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name


def test_time_is_period_index_times_period():
    data = scenario_data('swap4')
    data.update(duration_s=2.0, control_period_s=0.003, sample_period_s=0.3)
    data['duration_s'] = 2.4
    trace = run(data)
    assert np.array_equal(trace.t, np.arange(801) * 0.003)


def test_far_start_diverges_with_a_clear_report_and_no_nan():
    """The design note's case: 8 robots 18 m from their slots, sampled at 10 ms."""
    data = scenario_data('wedge8_figure_eight')
    for robot in data['robots']:
        robot['initial_pose'][0] -= 18.0
    trace = run(data)
    assert trace.diverged is not None
    assert trace.diverged['robot'] in trace.robot_ids
    assert trace.diverged['t_s'] < 1.0
    assert 'beyond' in trace.diverged['reason']
    for name in ('x', 'y', 'yaw', 'v', 'w', 'theta_hat', 'torque', 'lyapunov'):
        assert np.all(np.isfinite(getattr(trace, name))), name
    metrics = compute_metrics(trace)
    assert metrics['diverged'] == trace.diverged
    json.dumps(metrics, allow_nan=False)


def test_torque_limit_clips_and_counts():
    data = scenario_data('swap4')
    data['duration_s'] = 2.0
    data['robot_defaults']['torque_limit_nm'] = 0.5
    limited = run(data)
    assert np.all(limited.torque_limit_hits > 0)
    assert compute_metrics(limited)['torque_limit_hits'] == int(limited.torque_limit_hits.sum())
    # The commanded torque is recorded before the limit; the motion felt the limit.
    assert np.abs(limited.torque).max() > 0.5
    data['robot_defaults']['torque_limit_nm'] = None
    free = run(data)
    assert np.all(free.torque_limit_hits == 0)
    assert not np.allclose(free.v, limited.v)


def test_one_robot_alone_tracks():
    data = scenario_data('swap4')
    data['robots'] = [data['robots'][0]]
    data['duration_s'] = 120.0
    metrics = compute_metrics(run(data))
    assert metrics['min_clearance_m'] is None
    assert metrics['final_position_error_m'] < 0.1


# --- the torque loop beside the robot, and neighbour prediction --------------------

def at_robot(data, prediction=False, **changes):
    data = dict(data, torque_loop={'at': 'robot', 'period_s': 0.001},
                neighbour_prediction=prediction)
    data.update(changes)
    return parse_scenario(data)


@pytest.mark.slow
def test_torque_loop_at_robot_lyapunov_never_rises_at_a_20ms_network_period():
    """Fresh information, kinematic command every 20 ms, the loop at 1 ms: phi_II of
    (37) at every control instant never rises, over the close interaction."""
    trace = simulate(at_robot(scenario_data('swap4'), control_period_s=0.02, duration_s=30.0))
    assert trace.diverged is None and trace.lyapunov_applies
    rises = np.diff(trace.lyapunov)
    print(f'\nat robot, 20 ms / 1 ms: phi_II(0) = {trace.lyapunov[0]:.6g}, largest rise '
          f'{rises.max():.3g}, phi_II(30 s) = {trace.lyapunov[-1]:.6g}')
    assert rises.max() <= 1e-6 * trace.lyapunov[0]
    assert trace.lyapunov[-1] < 0.5 * trace.lyapunov[0]


def test_torque_loop_at_robot_starts_from_the_single_rate_torque_and_keeps_its_estimate():
    data = scenario_data('swap4')
    data.update(duration_s=1.0)
    single = run(data)
    loop = simulate(at_robot(data))
    assert loop.diverged is None
    # Same state, same estimate at t = 0: the same torque (the loop reads the
    # plant's heading, the controller its odometry's quaternion: a few ulps apart).
    assert loop.torque[0] == pytest.approx(single.torque[0], rel=1e-12, abs=1e-12)
    assert np.array_equal(loop.theta_hat[0], single.theta_hat[0])
    # The estimate moves in the loop, every substep, and is what the trace holds.
    assert not np.array_equal(loop.theta_hat[-1], loop.theta_hat[0])
    assert np.abs(loop.theta_hat[-1] - single.theta_hat[-1]).max() < 0.05
    again = simulate(at_robot(data))
    for name in ('x', 'y', 'theta_hat', 'torque', 'lyapunov'):
        assert np.array_equal(getattr(loop, name), getattr(again, name)), name


def test_prediction_changes_nothing_where_information_is_fresh():
    data = scenario_data('swap4')
    data.update(duration_s=3.0)
    plain = run(data)
    predicted = run(dict(data, neighbour_prediction=True))
    for name in ('x', 'y', 'yaw', 'v', 'w', 'phi_e', 'theta_hat', 'torque', 'lyapunov'):
        assert np.array_equal(getattr(plain, name), getattr(predicted, name)), name


@pytest.mark.slow
def test_sparse5_80ms_old_neighbours_diverge_single_rate_and_converge_with_the_robot_loop():
    """Issue 11's deterministic failure: five robots coming into range, 50 Hz, L = 20,
    neighbours 80 ms old. The single-rate law diverges; the torque loop beside the
    robot with prediction converges, with the figures of fresh information."""
    scenario = load_scenario(SCENARIOS / 'sparse5_circle.yaml')
    fresh = compute_metrics(simulate_fast(scenario))
    single = simulate_fast(scenario, delay_s=0.08)
    assert single.diverged is not None and single.diverged['t_s'] < 10.0
    fixed = compute_metrics(simulate_fast(at_robot(scenario_data('sparse5_circle'),
                                                   prediction=True), delay_s=0.08))
    print(f"\nsparse5, 80 ms: single-rate diverged at {single.diverged['t_s']} s "
          f"(robot {single.diverged['robot']}); at robot + prediction min clearance "
          f"{fixed['min_clearance_m']:.3f} m (fresh, single-rate {fresh['min_clearance_m']:.3f}), "
          f"final error {fixed['final_position_error_m']:.3f} m")
    assert fixed['diverged'] is False and fixed['collisions'] == 0
    assert fixed['final_position_error_m'] < 0.1
    assert abs(fixed['min_clearance_m'] - fresh['min_clearance_m']) < 0.02


@pytest.mark.slow
def test_swap4_at_20ms_with_80ms_old_neighbours_converges_with_the_robot_loop():
    scenario = at_robot(scenario_data('swap4'), prediction=True, control_period_s=0.02)
    metrics = compute_metrics(simulate_fast(scenario, delay_s=0.08))
    print(f"\nswap4, 20 ms, 80 ms-old neighbours, at robot + prediction: min clearance "
          f"{metrics['min_clearance_m']:.3f} m, final error "
          f"{metrics['final_position_error_m']:.3f} m")
    assert metrics['diverged'] is False and metrics['collisions'] == 0
    assert metrics['min_clearance_m'] > 1.0
    assert metrics['final_position_error_m'] < 0.1


# --- commands a robot refuses (formation_robot.command_guard) -------------------------

def test_a_torque_beyond_the_sanity_bound_is_not_applied_the_last_accepted_one_is():
    """The dynamics node's lockstep rule, in the simulation: robot 3's bound of 400 N m
    lies below the law's own 489 N m at 2 s, so some commands are refused; the robot
    then applies the last one it accepted, for ten periods, then zero torque. Its
    physics, replayed under that rule from the commanded torques of the trace, gives the
    trace's states bit for bit. (A bound below what the law commands is no safe
    setting: this run diverges at 4.6 s; the default is 1e6 N m.)"""
    data = scenario_data('swap4_50hz')
    data['duration_s'] = 3.0
    robot = next(entry for entry in data['robots'] if entry['id'] == 3)
    robot['torque_sanity_bound_nm'] = 400.0
    scenario = parse_scenario(data)
    trace = simulate(scenario)
    spec, col = scenario.robot(3), trace.robot_ids.index(3)
    plant = RobotPhysics(spec.physical, *spec.initial_pose)
    accepted, paths = None, set()
    for k in range(len(trace.t) - 1):
        tau = tuple(trace.torque[k, col])
        if max(map(abs, tau)) <= 400.0:
            accepted, applied = (k, tau), tau
            paths.add('accepted')
        elif accepted is not None and k - accepted[0] <= 10:
            applied = accepted[1]
            paths.add('last accepted')
        else:
            applied = (0.0, 0.0)
            paths.add('stale: zero torque')
        plant.step(*applied, scenario.control_period_s, scenario.substeps)
        assert (plant.state.x, plant.state.y, plant.v, plant.w) == (
            trace.x[k + 1, col], trace.y[k + 1, col], trace.v[k + 1, col],
            trace.w[k + 1, col]), k
    assert paths == {'accepted', 'last accepted', 'stale: zero torque'}
    assert trace.diverged is None


def test_a_kinematic_command_beyond_the_loops_bounds_is_not_taken(monkeypatch):
    """With the torque loop at the robot, a command beyond the loop's bounds is not
    taken: before any was, the loop brakes (robots 1 and 2 of swap4_realtime, whose
    |alpha_w| is 3.4-3.5 rad/s at rest, stay at rest under a bound of 3.3 rad/s);
    after, it keeps the one it had (a bound of 5 rad/s refuses nine commands at
    1.86-1.94 s: the run is the unbounded one bit for bit until then, and not after)."""
    data = scenario_data('swap4_realtime')
    data['duration_s'] = 3.0
    free = run(data)
    monkeypatch.setitem(SET_POINT_BOUNDS, 'max_alpha_w', (3.3, 'alpha_w', 'rad/s'))
    braking = run(dict(data, duration_s=0.5))
    at_rest = np.all(braking.v == 0.0, axis=0) & np.all(braking.w == 0.0, axis=0)
    assert dict(zip(braking.robot_ids, at_rest)) == {1: True, 2: True, 3: False, 4: False}
    monkeypatch.setitem(SET_POINT_BOUNDS, 'max_alpha_w', (5.0, 'alpha_w', 'rad/s'))
    holding = run(data)
    assert holding.diverged is None and free.diverged is None
    first = round(1.86 / 0.02)
    for name in ('x', 'y', 'v', 'w', 'theta_hat'):
        assert np.array_equal(getattr(holding, name)[:first + 1], getattr(free, name)[:first + 1])
    assert not np.array_equal(holding.w[first + 1], free.w[first + 1])
