"""Scenario files: the shipped ones load, and every broken assumption is refused."""

import copy
import dataclasses
import math
import random
from pathlib import Path

import pytest
import yaml

from formation_controller.pairs import PairConstants, default_pair_constants
from formation_controller.realization import TorqueLoop
from formation_controller.scenario import (
    DivergenceLimits,
    ScenarioError,
    load_scenario,
    parse_scenario,
)

SCENARIOS = Path(__file__).resolve().parents[1] / 'src' / 'formation_controller' / 'config' / 'scenarios'
SHIPPED = ('swap4', 'line6_sine', 'wedge8_figure_eight', 'sparse5_circle')


@pytest.fixture
def swap4():
    """The swap4 scenario as plain data, a fresh copy for each test to edit."""
    with open(SCENARIOS / 'swap4.yaml', encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def robot(data, robot_id):
    """The entry of ``robot_id`` in ``data['robots']``."""
    return next(entry for entry in data['robots'] if entry['id'] == robot_id)


def refused(data, *fragments):
    """Parse ``data``, expect a ScenarioError whose message holds every fragment."""
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message
    return message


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


def test_default_pair_constants_are_bitwise_symmetric():
    rng = random.Random(20240601)
    for _ in range(2000):
        R_i, R_j = rng.uniform(0.1, 2.0), rng.uniform(0.1, 2.0)
        Rc_i, Rc_j = R_i + rng.uniform(0.1, 8.0), R_j + rng.uniform(0.1, 8.0)
        l_i = (rng.uniform(-20, 20), rng.uniform(-20, 20))
        l_j = (rng.uniform(-20, 20), rng.uniform(-20, 20))
        ij = default_pair_constants(R_i, R_j, Rc_i, Rc_j, l_i, l_j)
        ji = default_pair_constants(R_j, R_i, Rc_j, Rc_i, l_j, l_i)
        assert (ij.a.hex(), ij.b.hex()) == (ji.a.hex(), ji.b.hex())
    assert default_pair_constants(1.0, 1.0, 6.0, 6.0, (2.5, 2.5), (-2.5, 2.5)) == PairConstants(2.0, 5.0)
    far = default_pair_constants(1.0, 0.5, 6.0, 3.0, (0.0, 0.0), (30.0, 40.0))
    assert far == PairConstants(1.5, 3.0)


# --- what is refused ---------------------------------------------------------------

def _parent(data, path):
    """The container that holds ``path[-1]``; a ``('robot', id)`` step picks a robot by id."""
    node = data
    for key in path[:-1]:
        node = robot(data, key[1]) if isinstance(key, tuple) else node[key]
    return node


def _set(path, value):
    """An edit that sets the entry at ``path`` to ``value``."""
    def edit(data):
        _parent(data, path)[path[-1]] = value
    return edit


def _delete(path):
    """An edit that removes the entry at ``path``."""
    def edit(data):
        del _parent(data, path)[path[-1]]
    return edit


R2 = ('robot', 2)


def _case(name, edit, *fragments):
    """A refusal: ``edit`` breaks swap4, and the message must hold every fragment."""
    return pytest.param(edit, fragments, id=name)


REFUSALS = [
    # unknown keys, at every level
    _case('unknown-top', _set(('colour',), 'red'), 'top level', "unknown key 'colour'"),
    _case('unknown-controller', _set(('controller', 'k1'), 1.0), 'controller', "unknown key 'k1'"),
    _case('unknown-divergence', _set(('divergence', 'max_accel'), 1.0), 'divergence', "'max_accel'"),
    _case('unknown-defaults', _set(('robot_defaults', 'colour'), 1), 'robot_defaults', "'colour'"),
    _case('unknown-defaults-physical', _set(('robot_defaults', 'physical', 'mass'), 1.0),
          'robot_defaults.physical', "'mass'"),
    _case('unknown-robot', _set((R2, 'speed'), 1.0), 'robot 2', "unknown key 'speed'"),
    _case('unknown-robot-physical', _set((R2, 'physical'), {'d33': 1.0}), 'robot 2.physical', "'d33'"),
    _case('unknown-pair', _set(('pairs',), [{'ids': [1, 2], 'c_m': 3.0}]), 'pairs[0]', "'c_m'"),
    _case('unknown-reference', _set(('reference', 'phase'), 0.0), 'reference', 'phase'),
    # missing required keys
    *[_case(f'missing-{key}', _delete((key,)), 'top level', f"missing key '{key}'")
      for key in ('name', 'duration_s', 'control_period_s', 'reference', 'controller', 'robots')],
    *[_case(f'missing-{key}', _delete(('controller', key)), 'controller', f"missing key '{key}'")
      for key in ('k0', 'k_phi', 'L_diag', 'gamma_diag', 'p')],
    _case('missing-offset', _delete((R2, 'offset_m')), 'robot 2', "missing key 'offset_m'"),
    _case('missing-pose', _delete((R2, 'initial_pose')), 'robot 2', "missing key 'initial_pose'"),
    _case('missing-id', _delete((R2, 'id')), 'robots[1]', "missing key 'id'"),
    _case('missing-safety-radius', _delete(('robot_defaults', 'safety_radius_m')),
          'robot 1', "missing key 'safety_radius_m'"),
    _case('missing-theta', _delete(('robot_defaults', 'theta_hat0')), 'robot 1', "'theta_hat0'"),
    _case('missing-physical', _delete(('robot_defaults', 'physical')), 'robot 1', "'physical'"),
    _case('missing-physical-key', _delete(('robot_defaults', 'physical', 'Iw')),
          'robot 1.physical', "missing key 'Iw'"),
    _case('missing-pair-ids', _set(('pairs',), [{'a_m': 2.0}]), 'pairs[0]', "missing key 'ids'"),
    # wrong types
    _case('bool-duration', _set(('duration_s',), True), 'duration_s', 'must be a number', 'bool'),
    _case('bool-k0', _set(('controller', 'k0'), False), 'controller.k0', 'must be a number'),
    _case('str-period', _set(('control_period_s',), '0.01'), 'control_period_s', 'must be a number'),
    _case('yaml-exponent', _set(('integration_step_s',), '1e-3'), 'integration_step_s', '1.0e-3'),
    _case('float-p', _set(('controller', 'p'), 3.0), 'controller.p', 'must be an integer'),
    _case('bool-p', _set(('controller', 'p'), True), 'controller.p', 'must be an integer'),
    _case('float-id', _set((R2, 'id'), 2.0), 'robots[1].id', 'must be an integer'),
    _case('negative-id', _set((R2, 'id'), -2), 'robots[1].id', 'negative'),
    _case('float-pair-id', _set(('pairs',), [{'ids': [1, 2.0]}]), 'pairs[0].ids[1]', 'must be an integer'),
    _case('int-name', _set(('name',), 7), 'name', 'string'),
    _case('list-controller', _set(('controller',), [0.9, 1.0]), 'controller', 'must be a mapping'),
    _case('str-reference', _set(('reference',), 'circle'), 'reference', 'must be a mapping'),
    _case('dict-robots', _set(('robots',), {'id': 1}), 'robots', 'must be a list'),
    _case('list-robot', _set(('robots',), [[1, 2]]), 'robots[0]', 'must be a mapping'),
    _case('dict-pairs', _set(('pairs',), {'ids': [1, 2]}), 'pairs', 'must be a list'),
    _case('scalar-offset', _set((R2, 'offset_m'), 2.5), 'robot 2.offset_m', 'list of 2 numbers'),
    _case('scalar-physical', _set((R2, 'physical'), 3.0), 'robot 2.physical', 'must be a mapping'),
    _case('null-physical', _set(('robot_defaults', 'physical', 'd11'), None),
          'robot_defaults.physical.d11', 'number'),
    _case('str-torque-limit', _set(('robot_defaults', 'torque_limit_nm'), 'none'),
          'torque_limit_nm', 'number'),
    # wrong list lengths
    _case('len-offset', _set((R2, 'offset_m'), [1.0, 2.0, 3.0]), 'robot 2.offset_m', '2 entries'),
    _case('len-pose', _set((R2, 'initial_pose'), [17.5, -2.5]), 'robot 2.initial_pose', '3 entries'),
    _case('len-L', _set(('controller', 'L_diag'), [20.0]), 'controller.L_diag', '2 entries'),
    _case('len-gamma', _set(('controller', 'gamma_diag'), [2] * 7), 'controller.gamma_diag', '6 entries'),
    _case('len-theta', _set((R2, 'theta_hat0'), [0] * 5), 'robot 2.theta_hat0', '6 entries'),
    _case('len-pair-ids', _set(('pairs',), [{'ids': [1, 2, 3]}]), 'pairs[0].ids', 'two robot ids'),
    # non-finite numbers
    _case('inf-duration', _set(('duration_s',), math.inf), 'duration_s', 'finite'),
    _case('nan-pose', _set((R2, 'initial_pose'), [math.nan, 0.0, 0.0]), 'robot 2.initial_pose[0]', 'finite'),
    _case('inf-theta', _set((R2, 'theta_hat0'), [0, 0, -math.inf, 0, 0, 0]),
          'robot 2.theta_hat0[2]', 'finite'),
    _case('nan-mass', _set((R2, 'physical'), {'mc': math.nan}), 'robot 2.physical.mc', 'finite'),
    _case('nan-reference', _set(('reference', 'radius_m'), math.nan), 'reference', 'finite'),
    # non-positive durations, periods, radii, gains
    *[_case(f'nonpositive-{key}-{value}', _set((key,), value), key, 'positive')
      for key in ('duration_s', 'control_period_s', 'sample_period_s', 'integration_step_s')
      for value in (0.0, -1.0)],
    _case('zero-R', _set((R2, 'safety_radius_m'), 0.0), 'robot 2.safety_radius_m', 'positive'),
    _case('negative-Rc', _set((R2, 'comm_radius_m'), -6.0), 'robot 2.comm_radius_m', 'positive'),
    *[_case(f'zero-{key}', _set(('controller', key), 0.0), f'controller.{key}', 'positive')
      for key in ('k0', 'k_phi')],
    _case('zero-L', _set(('controller', 'L_diag'), [20.0, 0.0]), 'controller.L_diag[1]', 'positive'),
    _case('negative-gamma', _set(('controller', 'gamma_diag'), [2, 2, 2, -2, 2, 2]),
          'controller.gamma_diag[3]', 'positive'),
    _case('zero-divergence', _set(('divergence', 'max_speed_mps'), 0),
          'divergence.max_speed_mps', 'positive'),
    _case('zero-torque', _set((R2, 'torque_limit_nm'), 0.0), 'robot 2.torque_limit_nm', 'positive'),
    _case('negative-b', _set(('pairs',), [{'ids': [1, 2], 'b_m': -4.0}]), 'pairs[0].b_m', 'positive'),
    # physics and reference refusals, passed on with the robot or block named
    _case('physics-error', _set((R2, 'physical'), {'r': -0.15}), 'robot 2.physical', 'r must be > 0'),
    _case('reference-zero-speed', _set(('reference', 'speed_mps'), 0.0), 'reference', 'nonzero'),
    _case('reference-unknown-type', _set(('reference', 'type'), 'spiral'), 'reference', 'spiral'),
    # robots
    _case('no-robots', _set(('robots',), []), 'robots', 'at least one robot'),
    _case('duplicate-id', _set((R2, 'id'), 3), 'duplicate id 3', 'robots[1]', 'robots[2]'),
    # Assumption 1.1
    _case('Rc-equal-R', _set((R2, 'comm_radius_m'), 1.0), 'Assumption 1.1', 'robot 2', 'comm_radius_m = 1 m'),
    _case('Rc-below-R', _set((R2, 'safety_radius_m'), 7.0), 'Assumption 1.1', 'robot 2'),
    # (7) initial clearance against a_ij
    _case('initial-clearance', _set((('robot', 3), 'initial_pose'), [12.5, -0.7, 1.5708]),
          'initial clearance (7): robots 1 and 3 start 1.80 m apart, not more than a_13 = 2.00 m'),
    _case('initial-clearance-equal', _set((('robot', 4), 'initial_pose'), [12.5, -0.5, 0.0]),
          'initial clearance (7)', 'robots 1 and 4', '2.00 m apart', 'a_14 = 2.00 m'),
    # (10) offset spacing
    _case('offset-spacing-equal', _set((R2, 'offset_m'), [0.5, 2.5]),
          'offset spacing (10)', 'robots 1 and 2', '2.00 m apart', 'R_1 + R_2 = 2.00 m'),
    _case('offset-spacing-less', _set((('robot', 4), 'offset_m'), [-1.5, -2.0]),
          'offset spacing (10)', 'robots 3 and 4'),
    # (26) k0 bound: 1 / (2 * 0.5 m/s) = 1
    _case('k0-at-bound', _set(('controller', 'k0'), 1.0), 'k0 bound (26)', 'controller.k0 = 1.00', '= 1.00'),
    _case('k0-above-bound', _set(('controller', 'k0'), 1.5), 'k0 bound (26)', '0.500 m/s'),
    _case('k0-faster-reference', _set(('reference', 'speed_mps'), 0.6), 'k0 bound (26)', '0.600 m/s'),
    # pair constants (21)
    _case('a-too-small', _set(('pairs',), [{'ids': [1, 2], 'a_m': 1.9}]),
          'pair constant a (21)', 'robots 1 and 2', 'a_12 = 1.90 m', 'R_1 + R_2 = 2.00 m'),
    _case('b-above-spacing', _set(('pairs',), [{'ids': [4, 3], 'b_m': 5.5}]),
          'pair constant b (21)', 'robots 3 and 4', 'b_34 = 5.50 m', '|l_3 - l_4|) = 5.00 m'),
    _case('b-above-Rc', _set(('pairs',), [{'ids': [1, 3], 'b_m': 6.5}]),
          'pair constant b (21)', 'robots 1 and 3', 'min(Rc_1, Rc_3', '= 6.00 m'),
    _case('b-equal-a', _set(('pairs',), [{'ids': [1, 2], 'a_m': 4.0, 'b_m': 4.0}]),
          'pair constants (21)', 'robots 1 and 2', 'b_12 = 4.00 m', 'not more than a_12 = 4.00 m'),
    _case('b-below-a', _set(('pairs',), [{'ids': [1, 2], 'a_m': 4.5, 'b_m': 4.0}]),
          'pair constants (21)', 'robots 1 and 2'),
    _case('b-below-a-by-default', _set(('robot_defaults', 'comm_radius_m'), 1.5),
          'pair constants (21)', 'robots 1 and 2', 'b_12 = 1.50 m', 'a_12 = 2.00 m', 'defaults'),
    _case('p-below-3', _set(('controller', 'p'), 2), 'bump order (21)', 'controller.p = 2', 'p >= 3'),
    # pairs entries
    _case('pair-unknown-robot', _set(('pairs',), [{'ids': [1, 5], 'b_m': 4.0}]),
          'pairs[0].ids', 'no robot 5', 'pair 1, 5'),
    _case('pair-same-robot', _set(('pairs',), [{'ids': [2, 2], 'b_m': 4.0}]),
          'pairs[0].ids', 'robot 2 twice'),
    _case('pair-twice', _set(('pairs',), [{'ids': [1, 2], 'b_m': 4.0}, {'ids': [2, 1], 'a_m': 2.5}]),
          'pairs[1]', 'robots 1 and 2', 'pairs[0]'),
    # whole numbers of control periods
    _case('sample-period-fraction', _set(('sample_period_s',), 0.015),
          'sample_period_s = 0.015', 'whole number'),
    _case('sample-period-below-control', _set(('sample_period_s',), 0.005),
          'sample_period_s = 0.005', 'whole number'),
    _case('duration-fraction', _set(('duration_s',), 150.005), 'duration_s = 150.005', 'whole number'),
    # where the torque loop runs, and prediction
    _case('torque-loop-not-mapping', _set(('torque_loop',), 'robot'), 'torque_loop', 'mapping'),
    _case('torque-loop-unknown-key', _set(('torque_loop',), {'at': 'robot', 'rate_hz': 1000}),
          'torque_loop', "unknown key 'rate_hz'"),
    _case('torque-loop-unknown-site', _set(('torque_loop',), {'at': 'motor'}),
          'torque_loop.at', 'controller, robot', "'motor'"),
    _case('torque-loop-period-zero', _set(('torque_loop',), {'at': 'robot', 'period_s': 0.0}),
          'torque_loop.period_s', 'positive'),
    _case('torque-loop-period-fraction',
          _set(('torque_loop',), {'at': 'robot', 'period_s': 0.0007}),
          'torque_loop.period_s = 0.0007', 'control_period_s = 0.01', 'whole number'),
    _case('torque-loop-period-above-step',
          _set(('torque_loop',), {'at': 'robot', 'period_s': 0.002}),
          'torque_loop.period_s = 0.002', 'integration_step_s = 0.001', 'one RK4 substep'),
    _case('prediction-not-bool', _set(('neighbour_prediction',), 'yes please'),
          'neighbour_prediction', 'true or false'),
    _case('prediction-int', _set(('neighbour_prediction',), 1), 'neighbour_prediction'),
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
