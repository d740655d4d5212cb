"""The runs of a study: every cell's scenario, every seed's start, one task per run.

A task is plain data (the scenario as the YAML mapping it would be written as, the
radio settings, the factors and the seed), so it crosses to a worker process or a
cluster as it is, and a failed run's scenario file is that mapping written out.
"""

import copy
import itertools

from formation_controller.config_fields import ScenarioError
from formation_lab.scenario import parse_scenario
from reference_generator.trajectories import TrajectoryError, from_config

from formation_studies.draws import DrawError, draw_start
from formation_studies.formations import formation_offsets
from formation_studies.study_spec import FACTORS, StudyError, cell_label, controller_name

#: The controller type of a scenario whose controller block names none.
DEFAULT_CONTROLLER = 'do_backstepping'


def cells(study):
    """Every cell of ``study``: a list of ``{factor: value}`` in :data:`FACTORS`
    order, the last factor varying fastest; one empty cell without a grid."""
    names = [factor for factor, _ in study.grid]
    return [dict(zip(names, values))
            for values in itertools.product(*(values for _, values in study.grid))]


def cell_scenario(study, factors):
    """The scenario data of a cell, each robot at its slot (the draws move them).

    Parameters
    ----------
    study : formation_studies.study_spec.Study
    factors : dict
        One cell of :func:`cells`.

    Returns
    -------
    dict
    """
    data = copy.deepcopy(study.base)
    if 'controller' in factors:
        value = factors['controller']
        block = data.get('controller')
        base_type = block.get('type', DEFAULT_CONTROLLER) if isinstance(block, dict) else None
        if isinstance(value, dict):
            # A controller's own realization: where its torque law runs.
            chosen = copy.deepcopy(value)
            if 'torque_loop' in chosen:
                data['torque_loop'] = chosen.pop('torque_loop')
            data['controller'] = chosen
        elif value != base_type:
            data['controller'] = {'type': value}
    if 'robots' in factors:
        shape, spacing = study.formation
        start = _start(data)
        data['robots'] = [{'id': k + 1, 'offset_m': [x, y],
                           'initial_pose': [start.x + x, start.y + y, start.phi]}
                          for k, (x, y) in enumerate(formation_offsets(shape, spacing,
                                                                       factors['robots']))]
    if 'comm_radius_m' in factors:
        data.setdefault('robot_defaults', {})
        data['robot_defaults'] = dict(data['robot_defaults'], comm_radius_m=factors['comm_radius_m'])
        data['robots'] = [{key: value for key, value in robot.items() if key != 'comm_radius_m'}
                          for robot in data['robots']]
    if 'control_period_s' in factors:
        data['control_period_s'] = factors['control_period_s']
    if 'torque_loop' in factors:
        data['torque_loop'] = dict(data.get('torque_loop') or {}, at=factors['torque_loop'])
    return data


def _start(data):
    try:
        return from_config(data['reference']).sample(0.0)
    except (TrajectoryError, KeyError, TypeError) as err:
        raise StudyError(f'scenario: reference: {err}') from None


def check_cells(study):
    """Parse every cell's scenario once; returns ``[(factors, data, Scenario)]``, ``data``
    with the base's initial poses, the Scenario (when the seeds draw positions) with
    every robot at its slot.

    Raises
    ------
    StudyError
        Naming the cell, if one cannot be run.
    """
    if 'robots' in dict(study.grid) and study.base.get('pairs'):
        raise StudyError('grid.robots: the base scenario\'s pairs block names its own robots; '
                         'a study over the number of robots takes the default pair constants')
    out = []
    for factors in cells(study):
        data = cell_scenario(study, factors)
        # Drawn positions need not start from a valid base start.
        checked = _at_slots(data) if study.draw.positions is not None else data
        try:
            scenario = parse_scenario(checked, source=f'cell {cell_label(factors)}')
        except ScenarioError as err:
            raise StudyError(str(err)) from None
        out.append((factors, data, scenario))
    return out


def _at_slots(data):
    """``data`` with every robot at its slot: always clear of the others (a_ij <
    b_ij <= |l_i - l_j|), so the cell validates whatever the base start was."""
    start = _start(data)
    out = copy.deepcopy(data)
    for robot in out['robots']:
        if 'offset_m' in robot and 'initial_pose' in robot:
            x, y = robot['offset_m']
            robot['initial_pose'] = [start.x + x, start.y + y, robot['initial_pose'][2]]
    return out


def build_tasks(study, engine='fast'):
    """One task per run of ``study``, cell by cell, seed by seed, to run on ``engine``
    (:data:`formation_lab.fast_engine.ENGINES`).

    Returns
    -------
    list of dict
        Keys ``run_id``, ``cell``, ``label``, ``factors`` (controllers by type),
        ``seed``, ``draws``, ``scenario`` (data), ``radio`` (``loss``, ``delay_s``,
        ``seed``), ``success_error_m`` and ``engine``.

    Raises
    ------
    StudyError
        If a cell cannot be run or a seed draws no start within ``max_draws``.
    """
    tasks = []
    starts = {}
    for index, (factors, data, scenario) in enumerate(check_cells(study)):
        pose_of = {entry['id']: tuple(float(v) for v in entry['initial_pose'])
                   for entry in data['robots']}
        robots = [(spec.id, spec.offset, pose_of[spec.id]) for spec in scenario.robots]
        ref = scenario.reference.sample(0.0)
        pair_a = {key: pc.a for key, pc in scenario.pairs.items()}
        # The start depends on the robots only: cells of the same robots share it.
        robots_key = repr((robots, sorted(pair_a.items())))
        plain = {factor: controller_name(value) if factor == 'controller' else value
                 for factor, value in factors.items()}
        for seed in study.seeds:
            key = (robots_key, seed)
            if key not in starts:
                try:
                    starts[key] = draw_start(study.draw, seed, robots, (ref.x, ref.y), pair_a,
                                             study.max_draws)
                except DrawError as err:
                    raise StudyError(f'cell {cell_label(factors)}: {err}') from None
            start = starts[key]
            tasks.append({
                'run_id': f'c{index:03d}-s{seed:04d}', 'cell': index,
                'label': cell_label(factors), 'factors': plain, 'seed': seed,
                'draws': start.draws,
                'scenario': _run_scenario(study, data, index, seed,
                                          [robot_id for robot_id, _, _ in robots], start),
                'radio': {'loss': factors.get('radio_loss', 0.0),
                          'delay_s': factors.get('radio_delay_s', 0.0), 'seed': seed},
                'success_error_m': study.success_error_m, 'engine': engine,
            })
    return tasks


def _run_scenario(study, data, cell, seed, ids, start):
    """The run's scenario: the cell's with the start of ``start`` (robots ``ids``)."""
    out = copy.deepcopy(data)
    out['name'] = f'{study.name}-c{cell:03d}-s{seed:04d}'
    drawn = dict(zip(ids, zip(start.poses, start.physical)))
    for robot in out['robots']:
        pose, physical = drawn[robot['id']]
        robot['initial_pose'] = list(pose)
        if physical:
            robot['physical'] = dict(robot.get('physical') or {}, **physical)
    return out


def factor_columns(study):
    """The factor columns of the runs table, in :data:`FACTORS` order."""
    given = dict(study.grid)
    return [factor for factor in FACTORS if factor in given]
