"""The runs of a study: one task per cell and seed, seeds paired across cells (the same
seed starts the same way whatever the controller or radio), every cell's scenario
validated before a run starts."""

import math
from itertools import combinations

import pytest

from formation_lab.scenario import parse_scenario
from formation_studies.study_spec import StudyError, load_study
from formation_studies.tasks import build_tasks, cells
from study_checks import write_study


def poses(task):
    return [robot['initial_pose'] for robot in task['scenario']['robots']]


def test_one_task_per_cell_and_seed_each_a_valid_scenario(tmp_path):
    study = load_study(write_study(tmp_path, grid={
        'controller': ['do_backstepping', 'barrier_qp'], 'radio_loss': [0.0, 0.2]}))
    tasks = build_tasks(study)
    assert len(tasks) == 4 * 2 == len({task['run_id'] for task in tasks})
    assert [c['controller'] for c in cells(study)] == ['do_backstepping'] * 2 + ['barrier_qp'] * 2
    for task in tasks:
        scenario = parse_scenario(task['scenario'])
        assert type(scenario.controller).__name__ == (
            'ControllerGains' if task['factors']['controller'] == 'do_backstepping'
            else 'BarrierQPGains')
        assert task['radio'] == {'loss': task['factors']['radio_loss'], 'delay_s': 0.0,
                                 'seed': task['seed']}


def test_a_controller_block_brings_its_own_realization_to_its_cells_only(tmp_path):
    two_rate = {'type': 'do_backstepping', 'torque_loop': {'at': 'robot', 'period_s': 0.001}}
    study = load_study(write_study(tmp_path, grid={'controller': [two_rate, 'potential_field']}))
    sites = {task['factors']['controller']: parse_scenario(task['scenario']).torque_loop.at_robot
             for task in build_tasks(study)}
    assert sites == {'do_backstepping': True, 'potential_field': False}


def test_seeds_are_paired_across_cells(tmp_path):
    """Same start and same drawn physics for a seed in every cell; another seed differs."""
    study = load_study(write_study(tmp_path, grid={
        'controller': ['do_backstepping', 'potential_field'], 'comm_radius_m': [5.0, 8.0]}))
    by_seed = {}
    for task in build_tasks(study):
        by_seed.setdefault(task['seed'], []).append(task)
    assert len(by_seed) == 2
    for seed, tasks in by_seed.items():
        assert len(tasks) == 4
        physical = [[robot['physical'] for robot in task['scenario']['robots']]
                    for task in tasks]
        assert all(p == physical[0] for p in physical)
        assert all(poses(task) == poses(tasks[0]) for task in tasks)
    assert poses(by_seed[0][0]) != poses(by_seed[1][0])


def test_the_number_of_robots_comes_from_the_formation(tmp_path):
    study = load_study(write_study(
        tmp_path, formation={'shape': 'ring', 'spacing_m': 5.0}, grid={'robots': [3, 5]},
        draw={'positions': {'around_opposite_slots_m': 0.5}}))
    tasks = build_tasks(study)
    counts = sorted({len(task['scenario']['robots']) for task in tasks})
    assert counts == [3, 5]
    for task in tasks:
        xy = [pose[:2] for pose in poses(task)]
        assert min(math.dist(a, b) for a, b in combinations(xy, 2)) > 2.0


def test_a_cell_that_cannot_run_is_refused_by_name(tmp_path):
    # A communication radius of 1.5 m is below a_ij = 2 m: b_ij <= a_ij, refused (21).
    study = load_study(write_study(tmp_path, grid={'comm_radius_m': [6.0, 1.5]}))
    with pytest.raises(StudyError, match=r'cell rc=1\.5: .*robot'):
        build_tasks(study)
