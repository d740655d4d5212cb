"""The fast study engine equals the reference engine bit for bit.

The fast engine (:mod:`formation_lab.fast_engine`) runs the kernels the per-robot
runtimes run, compiled, in the order the reference engine
(:func:`formation_lab.simulation.simulate`) runs them; so every trace is compared
whole, with ``==`` on every array (NaN where both have NaN), and the end of a run
that stops early word for word: every shipped scenario, drawn seeds of every
controller type in both realizations over lossy and delayed radios, and the robot
side's rules (the sanity bound, the torque limit, the brake for good, a stop for a
neighbour within ``a_ij``). The first test compiles the engine (or loads it from
numba's cache: tens of seconds once per tree).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from formation_lab.fast_engine import cache_dir, simulate_fast
from formation_lab.scenario import load_scenario, parse_scenario
from formation_lab.simulation import make_radio, simulate
from formation_loops.kernel import KERNELS, kernel
from formation_studies.study_spec import load_study
from formation_studies.tasks import build_tasks

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / 'scenarios').glob('*.yaml'))


def assert_same(reference, fast):
    """Every field of the two traces equal: arrays bit for bit, NaN for NaN."""
    for field in dataclasses.fields(reference):
        a, b = getattr(reference, field.name), getattr(fast, field.name)
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape, field.name
            same = (a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind == 'f' else a == b
            if not same.all():
                first = tuple(np.argwhere(~same)[0])
                pytest.fail(f'{field.name} differs first at {first}: {a[first]!r} != {b[first]!r}')
        else:
            assert a == b, field.name


def both(scenario, delay_s=0.0, loss=0.0, seed=0):
    reference = simulate(scenario, radio=make_radio(scenario, delay_s, loss, seed))
    fast = simulate_fast(scenario, delay_s, loss, seed)
    assert_same(reference, fast)
    return reference


def shortened(scenario, duration_s):
    return dataclasses.replace(scenario, duration_s=min(scenario.duration_s, duration_s))


@pytest.mark.parametrize('path', SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_runs_alike_on_both_engines(path):
    scenario = load_scenario(path)
    both(shortened(scenario, 0.5 if len(scenario.robots) > 10 else 8.0), 0.02, 0.1, 3)


def drawn_tasks():
    """Drawn starts and masses of the shipped studies: every controller type, and the
    paper's law in both realizations."""
    comparison = load_study(ROOT / 'studies' / 'baseline_comparison.yaml')
    two_rate = load_study(ROOT / 'studies' / 'paper_law_two_rate.yaml')
    tasks = []
    for study in (comparison, two_rate):
        short = dataclasses.replace(study, first_seed=11, runs_per_cell=2,
                                    base={**study.base, 'duration_s': 6.0})
        tasks += [task for task in build_tasks(short) if task['factors']['comm_radius_m'] == 6.0
                  and task['factors']['radio_loss'] > 0.0]
    return tasks


@pytest.mark.parametrize('task', drawn_tasks(), ids=lambda task: task['run_id'] + '-'
                         + task['factors']['controller'])
def test_drawn_seeds_of_every_controller_run_alike_over_a_lossy_delayed_radio(task):
    scenario = parse_scenario(task['scenario'])
    both(scenario, 0.03, task['radio']['loss'], task['radio']['seed'])


def variant(name, duration_s, edit):
    """Shipped scenario ``name`` shortened, its data changed by ``edit``."""
    data = yaml.safe_load((ROOT / 'scenarios' / f'{name}.yaml').read_text(encoding='utf-8'))
    data['duration_s'] = duration_s
    edit(data)
    return parse_scenario(data)


def test_the_torque_limit_clips_alike():
    def edit(data):
        data['robot_defaults'].update(torque_limit_nm=40.0)
    assert both(variant('swap4', 6.0, edit)).torque_limit_hits.sum() > 0


def test_commands_beyond_the_sanity_bound_are_refused_alike():
    # The law's first torques (about 500 N m from rest) are beyond the bound: the robots
    # coast, and stay where they are.
    def edit(data):
        data['robot_defaults'].update(torque_sanity_bound_nm=200.0)
    trace = both(variant('swap4', 2.0, edit))
    assert np.abs(trace.torque).max() > 200.0 and not trace.applied_torque.any()


def test_a_torque_loop_that_brakes_for_good_does_so_alike():
    def edit(data):
        data['robot_defaults'].update(torque_sanity_bound_nm=30.0)
    trace = both(variant('swap4_realtime', 6.0, edit))
    assert np.abs(trace.applied_torque).max() <= 30.0


def test_runs_that_end_early_end_alike():
    ends = [both(variant('swap4_50hz', 4.0, lambda data: None), 0.1, 0.3, 1).diverged,
            both(variant('sparse5_circle', 8.0, lambda data: None), 0.1, 0.0, 1).diverged]
    assert [end['reason'].split()[0] for end in ends] == ['speed', 'yaw']


def test_a_neighbour_within_a_ij_stops_the_run_alike():
    # A start the scenario's own checks refuse: robot 2 within a_12 of robot 1.
    scenario = shortened(load_scenario(ROOT / 'scenarios' / 'swap4.yaml'), 1.0)
    robots = list(scenario.robots)
    robots[1] = dataclasses.replace(robots[1], initial_pose=(13.6, -2.5, 1.5708))
    end = both(dataclasses.replace(scenario, robots=tuple(robots))).diverged
    assert end['kind'] == 'safety violation' and end['t_s'] == 0.0, end


def test_the_period_loop_runs_as_plain_python_too():
    scenario = shortened(load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml'), 0.5)
    assert_same(simulate_fast(scenario, 0.04, 0.2, 5),
                simulate_fast(scenario, 0.04, 0.2, 5, compiled=False))


def test_a_changed_kernel_is_compiled_afresh():
    before = cache_dir()

    @kernel
    def extra(x):
        return x

    try:
        assert cache_dir() != before
    finally:
        KERNELS.remove(extra)
    assert cache_dir() == before


def test_a_velocity_output_of_the_paper_law_runs_alike():
    def edit(data):
        data['robot_defaults']['output'] = 'velocity'
    both(variant('swap4', 6.0, edit), 0.02, 0.1, 2)


def test_a_whole_minute_of_a_drawn_crossing_runs_alike():
    # Long enough for the crossing (the swap passes near an unstable equilibrium,
    # where differences in the last bit would grow).
    task = drawn_tasks()[0]
    data = dict(task['scenario'], duration_s=60.0)
    trace = both(parse_scenario(data), 0.0, task['radio']['loss'], task['radio']['seed'])
    assert trace.diverged is None
