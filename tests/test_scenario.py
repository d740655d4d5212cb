"""Scenario files (scenario): the shipped ones load, what is optional takes its default,
overrides reach the robots and pairs they name, and a file that breaks the schema is
refused naming where. The refusals of typed values are in test_config_fields.py, those
of the paper's assumptions in test_assumptions.py."""

import copy
import dataclasses
import math
import os
from pathlib import Path

import pytest
import yaml

from formation_controller.pairs import PairConstants
from formation_controller.realization import TorqueLoop
from formation_lab.scenario import (
    DivergenceLimits,
    ScenarioError,
    load_scenario,
    parse_scenario,
)
from trial_checks import SCENARIOS, R2, delete_at, refusal, refused, robot, set_at

SHIPPED = ('swap4', 'line6_sine', 'wedge8_figure_eight', 'sparse5_circle')


# --- the shipped scenarios ---------------------------------------------------------

@pytest.mark.parametrize('name', SHIPPED)
def test_shipped_scenario_loads(name):
    scenario = load_scenario(SCENARIOS / f'{name}.yaml')
    assert scenario.name == name
    assert scenario.sample_period_s == 0.1
    assert [spec.id for spec in scenario.robots] == list(range(1, len(scenario.robots) + 1))


def test_top_level_symlink_reaches_the_shipped_scenarios():
    top = Path(__file__).resolve().parents[1] / 'scenarios'
    assert {path.stem for path in top.glob('*.yaml')} >= set(SHIPPED)


def test_swap4_numbers():
    scenario = load_scenario(SCENARIOS / 'swap4.yaml')
    assert scenario.duration_s == 150.0
    assert scenario.control_period_s == 0.01
    assert scenario.n_periods == 15000
    assert scenario.sample_every == 10
    assert scenario.substeps == 10
    assert scenario.reference.max_speed == pytest.approx(0.5)
    assert scenario.controller.k0 == 0.9
    assert scenario.controller.L_diag == (20.0, 20.0)
    assert scenario.controller.gamma_diag == (2.0,) * 6
    assert scenario.controller.p == 3
    assert scenario.divergence == DivergenceLimits(20.0, 60.0)
    assert len(scenario.robots) == 4
    # Each robot starts in the slot of the diagonally opposite one, around q_od(0) = (15, 0).
    for spec in scenario.robots:
        assert spec.initial_pose[0] == pytest.approx(15.0 - spec.offset[0])
        assert spec.initial_pose[1] == pytest.approx(-spec.offset[1])
        assert spec.initial_pose[2] == 1.5708
        assert spec.physical.d11 == spec.physical.d22 == 5.0
        assert spec.torque_limit is None
        assert spec.theta_hat0 == (0.0,) * 6
    neighbours = {(1, 2), (2, 3), (3, 4), (1, 4)}
    diagonals = {(1, 3), (2, 4)}
    assert set(scenario.pairs) == neighbours | diagonals
    for key in neighbours:
        assert scenario.pairs[key] == PairConstants(a=2.0, b=5.0)
    for key in diagonals:
        assert scenario.pairs[key] == PairConstants(a=2.0, b=6.0)


def test_wedge8_has_the_damping_mismatch_and_spacing():
    scenario = load_scenario(SCENARIOS / 'wedge8_figure_eight.yaml')
    mismatched = {spec.id for spec in scenario.robots if spec.physical.d11 != spec.physical.d22}
    assert mismatched == {2, 5, 7}
    slots = [spec.offset for spec in scenario.robots]
    assert min(math.dist(p, q) for k, p in enumerate(slots) for q in slots[k + 1:]) >= 3.0


# swap4 is left out: it starts across the formation on purpose.
@pytest.mark.parametrize('name', ['line6_sine', 'wedge8_figure_eight'])
def test_shipped_scenario_starts_near_its_slots(name):
    scenario = load_scenario(SCENARIOS / f'{name}.yaml')
    q0 = scenario.reference.derivatives(0.0)[0]
    for spec in scenario.robots:
        slot = (q0[0] + spec.offset[0], q0[1] + spec.offset[1])
        # About 2 m: the rate and gains are good for errors of that size (design note, sec. 6).
        assert math.dist(slot, spec.initial_pose[:2]) <= 2.5
    # A margin of k0 under its bound (26), not just the bound.
    assert scenario.controller.k0 <= 0.9 / (2.0 * scenario.reference.max_speed)


# --- what is accepted --------------------------------------------------------------

def test_optional_keys_take_their_defaults(swap4):
    for key in ('sample_period_s', 'integration_step_s', 'divergence'):
        del swap4[key]
    del swap4['robot_defaults']['torque_limit_nm']
    scenario = parse_scenario(swap4)
    assert scenario.sample_period_s == 0.1
    assert scenario.integration_step_s == 0.001
    assert scenario.divergence == DivergenceLimits()
    assert all(spec.torque_limit is None for spec in scenario.robots)
    assert scenario.torque_loop == TorqueLoop('controller', 0.001)
    assert scenario.neighbour_prediction is False
    assert scenario.robot_namespace == '/robot_{id}'
    assert scenario.robot_names.topic(3, 'odom') == '/robot_3/odom'


def test_robots_may_live_in_other_namespaces(swap4):
    swap4['robot_namespace'] = '/fleet/tb3_{id}'
    robots = parse_scenario(swap4).robot_names
    assert robots.topic(2, 'odom') == '/fleet/tb3_2/odom'
    assert robots.node(2, 'robot_sim') == '/fleet/tb3_2/robot_sim'


def test_torque_loop_at_robot_takes_one_substep_per_loop_step(swap4):
    swap4.update(control_period_s=0.02, integration_step_s=0.002,
                 torque_loop={'at': 'robot', 'period_s': 0.0005}, neighbour_prediction=True)
    scenario = parse_scenario(swap4)
    assert scenario.torque_loop.at_robot and scenario.torque_loop.period_s == 0.0005
    assert scenario.substeps == 40
    assert scenario.neighbour_prediction is True
    # The period alone, or the site alone, keeps the other default.
    swap4['torque_loop'] = {'at': 'robot'}
    assert parse_scenario(swap4).substeps == 20
    swap4['torque_loop'] = {'period_s': 0.003}
    assert parse_scenario(swap4).substeps == 10   # at the controller: integration_step_s


def test_one_robot_is_enough(swap4):
    swap4['robots'] = swap4['robots'][:1]
    scenario = parse_scenario(swap4)
    assert [spec.id for spec in scenario.robots] == [1]
    assert dict(scenario.pairs) == {}


def test_robots_come_sorted_by_id(swap4):
    swap4['robots'].reverse()
    scenario = parse_scenario(swap4)
    assert [spec.id for spec in scenario.robots] == [1, 2, 3, 4]
    assert scenario.robot(3).offset == (-2.5, -2.5)
    with pytest.raises(KeyError, match='9'):
        scenario.robot(9)


def test_robot_defaults_can_be_left_out_when_every_robot_says_everything(swap4):
    defaults = swap4.pop('robot_defaults')
    for entry in swap4['robots']:
        entry.update(copy.deepcopy(defaults))
    assert parse_scenario(swap4).robots == load_scenario(SCENARIOS / 'swap4.yaml').robots


def test_physical_override_merges_key_by_key(swap4):
    robot(swap4, 2)['physical'] = {'d22': 3.0}
    scenario = parse_scenario(swap4)
    changed, unchanged = scenario.robot(2).physical, scenario.robot(1).physical
    assert (changed.d22, unchanged.d22) == (3.0, 5.0)
    for name in ('r', 'b', 'a', 'mc', 'mw', 'Ic', 'Iw', 'Im', 'd11'):
        assert getattr(changed, name) == getattr(unchanged, name), name


def test_safety_radius_override_moves_the_pair_constants(swap4):
    robot(swap4, 1)['safety_radius_m'] = 0.5
    scenario = parse_scenario(swap4)
    assert scenario.robot(1).safety_radius == 0.5
    assert scenario.robot(2).safety_radius == 1.0
    assert scenario.pair(1, 2) == PairConstants(a=1.5, b=5.0)
    assert scenario.pair(2, 3) == PairConstants(a=2.0, b=5.0)


def test_other_per_robot_overrides(swap4):
    robot(swap4, 3).update(comm_radius_m=4.0, theta_hat0=[1, 2, 3, 4, 5, 6], torque_limit_nm=7.5)
    scenario = parse_scenario(swap4)
    spec = scenario.robot(3)
    assert spec.comm_radius == 4.0
    assert spec.theta_hat0 == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert spec.torque_limit == 7.5
    assert scenario.robot(4).torque_limit is None
    # Rc_3 = 4 is now the smallest of the three bounds on b for robot 3's pairs.
    assert scenario.pair(1, 3).b == 4.0
    assert scenario.pair(3, 4).b == 4.0


def test_the_torque_sanity_bound_always_exists_and_lies_above_the_torque_limit(swap4):
    assert all(spec.torque_sanity_bound == 1e6 for spec in parse_scenario(swap4).robots)
    swap4['robot_defaults'].update(torque_limit_nm=40.0, torque_sanity_bound_nm=2000)
    robot(swap4, 3)['torque_sanity_bound_nm'] = 600.0
    scenario = parse_scenario(swap4)
    assert [spec.torque_sanity_bound for spec in scenario.robots] == [2000.0, 2000.0, 600.0,
                                                                      2000.0]
    robot(swap4, 3)['torque_sanity_bound_nm'] = 40.0
    refused(swap4, 'robot 3.torque_sanity_bound_nm', 'must be above the torque limit (40 N m)')
    robot(swap4, 3)['torque_sanity_bound_nm'] = None
    refused(swap4, 'robot 3.torque_sanity_bound_nm: must be a number')
    del robot(swap4, 3)['torque_sanity_bound_nm']
    swap4['robot_defaults']['torque_sanity_bound_nm'] = 0.0
    refused(swap4, 'robot_defaults.torque_sanity_bound_nm: must be positive')


def test_pair_overrides_within_limits(swap4):
    swap4['pairs'] = [
        {'ids': [2, 1], 'a_m': 2.5, 'b_m': 4.0},
        {'ids': [1, 3], 'b_m': 5.5},
        {'ids': [3, 4], 'a_m': 2.0, 'b_m': 5.0},
    ]
    scenario = parse_scenario(swap4)
    assert scenario.pair(1, 2) is scenario.pair(2, 1)
    assert scenario.pair(2, 1) == PairConstants(a=2.5, b=4.0)
    assert scenario.pair(3, 1) == PairConstants(a=2.0, b=5.5)
    assert scenario.pair(4, 3) == PairConstants(a=2.0, b=5.0)
    assert scenario.pair(2, 4) == PairConstants(a=2.0, b=6.0)
    with pytest.raises(KeyError):
        scenario.pair(1, 1)
    with pytest.raises(KeyError):
        scenario.pair(1, 7)


def test_scenario_is_frozen_and_keeps_the_reference_block(swap4):
    scenario = parse_scenario(swap4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.duration_s = 1.0
    assert dict(scenario.reference_config) == swap4['reference']
    with pytest.raises(TypeError):
        scenario.reference_config['radius_m'] = 1.0
    with pytest.raises(TypeError):
        scenario.pairs[(1, 2)] = PairConstants(a=2.0, b=3.0)
    # Later edits of the input do not reach the scenario.
    swap4['reference']['center_m'][0] = 99.0
    assert scenario.reference_config['center_m'][0] == 0.0


def test_substeps_round_up_to_respect_the_largest_step(swap4):
    swap4['integration_step_s'] = 0.003
    assert parse_scenario(swap4).substeps == 4
    swap4['integration_step_s'] = 0.02
    assert parse_scenario(swap4).substeps == 1


def test_ints_are_fine_for_floats(swap4):
    swap4['duration_s'] = 150
    robot(swap4, 1)['initial_pose'] = [12, -3, 2]
    scenario = parse_scenario(swap4)
    assert scenario.duration_s == 150.0 and isinstance(scenario.duration_s, float)
    assert scenario.robot(1).initial_pose == (12.0, -3.0, 2.0)


# --- what is refused ---------------------------------------------------------------

REFUSALS = [
    # unknown keys, at every level
    refusal('unknown-top', set_at(('colour',), 'red'), 'top level', "unknown key 'colour'"),
    refusal('unknown-controller', set_at(('controller', 'k1'), 1.0),
            'controller', "unknown key 'k1'"),
    refusal('unknown-divergence', set_at(('divergence', 'max_accel'), 1.0),
            'divergence', "'max_accel'"),
    refusal('unknown-defaults', set_at(('robot_defaults', 'colour'), 1),
            'robot_defaults', "'colour'"),
    refusal('unknown-defaults-physical', set_at(('robot_defaults', 'physical', 'mass'), 1.0),
            'robot_defaults.physical', "'mass'"),
    refusal('unknown-robot', set_at((R2, 'speed'), 1.0), 'robot 2', "unknown key 'speed'"),
    refusal('unknown-robot-physical', set_at((R2, 'physical'), {'d33': 1.0}),
            'robot 2.physical', "'d33'"),
    refusal('unknown-pair', set_at(('pairs',), [{'ids': [1, 2], 'c_m': 3.0}]),
            'pairs[0]', "'c_m'"),
    refusal('unknown-reference', set_at(('reference', 'phase'), 0.0), 'reference', 'phase'),
    # missing required keys
    *[refusal(f'missing-{key}', delete_at((key,)), 'top level', f"missing key '{key}'")
      for key in ('name', 'duration_s', 'control_period_s', 'reference', 'controller', 'robots')],
    # controller types: each refuses the keys of the others
    refusal('controller-type', set_at(('controller',), {'type': 'pid'}), 'controller.type',
            'do_backstepping, barrier_qp, potential_field'),
    refusal('baseline-law-gain', set_at(('controller',), {'type': 'barrier_qp', 'k0': 0.5}),
            'controller (type barrier_qp)', "'k0'", 'refuses the gains of the others'),
    refusal('law-baseline-gain', set_at(('controller', 'k_p'), 1.0), 'controller', "'k_p'"),
    refusal('baseline-gain-sign', set_at(('controller',), {'type': 'potential_field',
                                                           'k_p': -1.0}),
            'controller.k_p', 'positive'),
    refusal('repulsion-inside-a', set_at(('controller',), {'type': 'potential_field',
                                                           'repulsion_distance_m': 1.5}),
            'repulsion_distance_m', 'a_12'),
    refusal('missing-offset', delete_at((R2, 'offset_m')), 'robot 2', "missing key 'offset_m'"),
    refusal('missing-pose', delete_at((R2, 'initial_pose')),
            'robot 2', "missing key 'initial_pose'"),
    refusal('missing-id', delete_at((R2, 'id')), 'robots[1]', "missing key 'id'"),
    refusal('missing-safety-radius', delete_at(('robot_defaults', 'safety_radius_m')),
            'robot 1', "missing key 'safety_radius_m'"),
    refusal('missing-theta', delete_at(('robot_defaults', 'theta_hat0')),
            'robot 1', "'theta_hat0'"),
    refusal('missing-physical', delete_at(('robot_defaults', 'physical')),
            'robot 1', "'physical'"),
    refusal('missing-physical-key', delete_at(('robot_defaults', 'physical', 'Iw')),
            'robot 1.physical', "missing key 'Iw'"),
    refusal('missing-pair-ids', set_at(('pairs',), [{'a_m': 2.0}]),
            'pairs[0]', "missing key 'ids'"),
    # values the schema checks itself
    refusal('negative-id', set_at((R2, 'id'), -2), 'robots[1].id', 'negative'),
    refusal('int-name', set_at(('name',), 7), 'name', 'string'),
    refusal('dict-robots', set_at(('robots',), {'id': 1}), 'robots', 'must be a list'),
    refusal('dict-pairs', set_at(('pairs',), {'ids': [1, 2]}), 'pairs', 'must be a list'),
    refusal('len-pair-ids', set_at(('pairs',), [{'ids': [1, 2, 3]}]),
            'pairs[0].ids', 'two robot ids'),
    # physics and reference refusals, passed on with the robot or block named
    refusal('physics-error', set_at((R2, 'physical'), {'r': -0.15}),
            'robot 2.physical', 'r must be > 0'),
    refusal('reference-zero-speed', set_at(('reference', 'speed_mps'), 0.0),
            'reference', 'nonzero'),
    refusal('reference-unknown-type', set_at(('reference', 'type'), 'spiral'),
            'reference', 'spiral'),
    refusal('nan-reference', set_at(('reference', 'radius_m'), math.nan), 'reference', 'finite'),
    # robots
    refusal('no-robots', set_at(('robots',), []), 'robots', 'at least one robot'),
    refusal('duplicate-id', set_at((R2, 'id'), 3), 'duplicate id 3', 'robots[1]', 'robots[2]'),
    # Assumption 1.1
    refusal('Rc-equal-R', set_at((R2, 'comm_radius_m'), 1.0),
            'Assumption 1.1', 'robot 2', 'comm_radius_m = 1 m'),
    refusal('Rc-below-R', set_at((R2, 'safety_radius_m'), 7.0), 'Assumption 1.1', 'robot 2'),
    # the bump order of (21)
    refusal('p-below-3', set_at(('controller', 'p'), 2),
            'bump order (21)', 'controller.p = 2', 'p >= 3'),
    # pairs entries
    refusal('pair-unknown-robot', set_at(('pairs',), [{'ids': [1, 5], 'b_m': 4.0}]),
            'pairs[0].ids', 'no robot 5', 'pair 1, 5'),
    refusal('pair-same-robot', set_at(('pairs',), [{'ids': [2, 2], 'b_m': 4.0}]),
            'pairs[0].ids', 'robot 2 twice'),
    refusal('pair-twice',
            set_at(('pairs',), [{'ids': [1, 2], 'b_m': 4.0}, {'ids': [2, 1], 'a_m': 2.5}]),
            'pairs[1]', 'robots 1 and 2', 'pairs[0]'),
    # whole numbers of control periods
    refusal('sample-period-fraction', set_at(('sample_period_s',), 0.015),
            'sample_period_s = 0.015', 'whole number'),
    refusal('sample-period-below-control', set_at(('sample_period_s',), 0.005),
            'sample_period_s = 0.005', 'whole number'),
    refusal('duration-fraction', set_at(('duration_s',), 150.005),
            'duration_s = 150.005', 'whole number'),
    # where the torque loop runs, and prediction
    refusal('torque-loop-not-mapping', set_at(('torque_loop',), 'robot'), 'torque_loop', 'mapping'),
    refusal('torque-loop-unknown-key', set_at(('torque_loop',), {'at': 'robot', 'rate_hz': 1000}),
            'torque_loop', "unknown key 'rate_hz'"),
    refusal('torque-loop-unknown-site', set_at(('torque_loop',), {'at': 'motor'}),
            'torque_loop.at', 'controller, robot', "'motor'"),
    refusal('torque-loop-period-zero', set_at(('torque_loop',), {'at': 'robot', 'period_s': 0.0}),
            'torque_loop.period_s', 'positive'),
    refusal('torque-loop-period-fraction',
            set_at(('torque_loop',), {'at': 'robot', 'period_s': 0.0007}),
            'torque_loop.period_s = 0.0007', 'control_period_s = 0.01', 'whole number'),
    refusal('torque-loop-period-above-step',
            set_at(('torque_loop',), {'at': 'robot', 'period_s': 0.002}),
            'torque_loop.period_s = 0.002', 'integration_step_s = 0.001', 'one RK4 substep'),
    refusal('prediction-not-bool', set_at(('neighbour_prediction',), 'yes please'),
            'neighbour_prediction', 'true or false'),
    refusal('prediction-int', set_at(('neighbour_prediction',), 1), 'neighbour_prediction'),
    refusal('namespace-without-id', set_at(('robot_namespace',), '/robot'), 'robot_namespace',
            '{id} once'),
    refusal('namespace-relative', set_at(('robot_namespace',), 'robot_{id}'), 'robot_namespace',
            'absolute ROS namespace'),
    refusal('namespace-token-digit', set_at(('robot_namespace',), '/fleet/{id}'),
            'robot_namespace', 'starting with a digit'),
    refusal('namespace-braces', set_at(('robot_namespace',), '/r_{id}_{x}'), 'robot_namespace',
            'absolute ROS namespace'),
]


@pytest.mark.parametrize(('edit', 'fragments'), REFUSALS)
def test_refusal(swap4, edit, fragments):
    edit(swap4)
    refused(swap4, *fragments)


def test_refusal_message_starts_with_the_source(swap4):
    swap4['controller']['p'] = 2
    with pytest.raises(ScenarioError, match=r'^trial\.yaml: bump order'):
        parse_scenario(swap4, source='trial.yaml')


def test_physics_error_is_chained(swap4):
    robot(swap4, 2)['physical'] = {'mc': -1.0}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(swap4)
    assert type(info.value.__cause__).__name__ == 'PhysicsError'


def test_top_level_must_be_a_mapping():
    refused([1, 2, 3], 'top level', 'must be a mapping')
    refused(None, 'top level', 'must be a mapping')


def test_load_names_the_path_on_file_errors(tmp_path):
    missing = tmp_path / 'absent.yaml'
    with pytest.raises(ScenarioError, match='absent.yaml'):
        load_scenario(missing)
    broken = tmp_path / 'broken.yaml'
    broken.write_text('name: [unclosed\n', encoding='utf-8')
    with pytest.raises(ScenarioError, match='broken.yaml.*not valid YAML'):
        load_scenario(broken)
    empty = tmp_path / 'empty.yaml'
    empty.write_text('', encoding='utf-8')
    with pytest.raises(ScenarioError, match='empty.yaml.*must be a mapping'):
        load_scenario(empty)


def test_load_names_the_path_on_validation_errors(tmp_path, swap4):
    swap4['controller']['k0'] = 2.0
    path = tmp_path / 'fast.yaml'
    path.write_text(yaml.safe_dump(swap4), encoding='utf-8')
    with pytest.raises(ScenarioError, match=r'fast\.yaml: k0 bound \(26\)'):
        load_scenario(path)


def test_a_trial_too_long_or_too_large_is_refused_before_anything_is_allocated(swap4):
    refused({**swap4, 'duration_s': 1e12}, 'duration_s = 1e+12 s', 'more than the 86400 s')
    refused({**swap4, 'duration_s': 80000.0, 'control_period_s': 0.001},
            '8e+07 periods', 'more than the 1e+07')
    many = [{**swap4['robots'][0], 'id': k} for k in range(1, 202)]
    refused({**swap4, 'robots': many}, '201 robots, more than the 200')


def test_an_error_quotes_only_a_short_prefix_of_a_huge_value(swap4):
    message = refused({**swap4, 'name': ['x' * 10_000] * 1000}, 'name: must be a non-empty string')
    assert len(message) < 300, message


def test_a_scenario_file_is_read_within_bounds(tmp_path):
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    with pytest.raises(ScenarioError, match='fifo.yaml: not a regular file'):
        load_scenario(fifo)
    with pytest.raises(ScenarioError, match='not a regular file'):
        load_scenario(tmp_path)
    big = tmp_path / 'big.yaml'
    big.write_text('# ' + 'x' * (2 << 20) + '\n', encoding='utf-8')
    with pytest.raises(ScenarioError, match='big.yaml: .* bytes, more than'):
        load_scenario(big)
    syntax = tmp_path / 'syntax.yaml'
    syntax.write_text('name: swap4\nrobots: [1, 2\n', encoding='utf-8')
    with pytest.raises(ScenarioError) as info:
        load_scenario(syntax)
    assert str(info.value).startswith(f'{syntax}:3:1: not valid YAML')
    assert '\n' not in str(info.value)


def test_a_velocity_robot_cannot_take_the_torque_loop(swap4):
    swap4['torque_loop'] = {'at': 'robot', 'period_s': 0.001}
    robot(swap4, 3)['output'] = 'velocity'
    refused(swap4, 'torque_loop.at: robot', 'robots [3] have output: velocity')


def test_a_controller_block_without_gains_takes_the_defaults(swap4):
    shipped = parse_scenario(copy.deepcopy(swap4)).controller
    swap4['controller'] = {'type': 'do_backstepping'}
    assert parse_scenario(swap4).controller == shipped


@pytest.mark.parametrize('kind', ['barrier_qp', 'potential_field'])
def test_a_baseline_type_alone_is_complete_and_drives_velocity_robots(swap4, kind):
    swap4['controller'] = {'type': kind}
    scenario = parse_scenario(swap4)
    assert type(scenario.controller).__name__ == {
        'barrier_qp': 'BarrierQPGains', 'potential_field': 'PotentialFieldGains'}[kind]
    assert {spec.output for spec in scenario.robots} == {'velocity'}


def test_a_baseline_refuses_the_torque_loop_at_the_robot(swap4):
    swap4['controller'] = {'type': 'barrier_qp'}
    swap4['torque_loop'] = {'at': 'robot', 'period_s': 0.001}
    refused(swap4, 'torque_loop.at', 'kinematic baseline')
