"""Study files: the shipped study loads; a malformed one is refused with a message that
starts with its path and names the key."""

import pytest

from formation_studies.study_spec import StudyError, cell_label, load_study, merge
from study_checks import ROOT, write_study


def test_the_shipped_study_loads_and_holds_540_runs():
    study = load_study(ROOT / 'studies' / 'baseline_comparison.yaml')
    grid = dict(study.grid)
    assert grid['controller'] == ('do_backstepping', 'barrier_qp', 'potential_field')
    assert len(grid['comm_radius_m']) == 3 and grid['radio_loss'] == (0.0, 0.1)
    assert study.runs_per_cell == 30
    assert study.phase == ('comm_radius_m', 'radio_loss')


def test_overrides_merge_key_by_key(tmp_path):
    study = load_study(write_study(tmp_path))
    assert study.base['duration_s'] == 1.0
    assert study.base['reference']['radius_m'] == 15.0
    assert merge({'a': {'b': 1, 'c': 2}}, {'a': {'c': 3}}) == {'a': {'b': 1, 'c': 3}}


def test_the_hash_covers_the_study_and_its_scenario(tmp_path):
    first = load_study(write_study(tmp_path)).sha256
    again = load_study(write_study(tmp_path)).sha256
    other = load_study(write_study(tmp_path, seeds={'runs_per_cell': 3})).sha256
    assert first == again != other


REFUSALS = [
    ({'seeds': {'runs_per_cell': 0}}, 'seeds.runs_per_cell'),
    ({'seeds': {'runs_per_cell': 2, 'last': 4}}, "'last'"),
    ({'grid': {'radio_loss': [0.0, 1.0]}}, 'grid.radio_loss[1]'),
    ({'grid': {'radio_loss': []}}, 'non-empty list'),
    ({'grid': {'radio_loss': [0.1, 0.1]}}, 'twice'),
    ({'grid': {'torque_loop': ['motor']}}, 'grid.torque_loop[0]'),
    ({'grid': {'speed': [1.0]}}, "'speed'"),
    ({'grid': {'controller': ['barrier_qp', {'type': 'barrier_qp', 'k_p': 2.0}]}}, 'twice'),
    ({'grid': {'robots': [3, 4]}}, 'formation block'),
    ({'draw': {'positions': {'around_initial_m': 1.0, 'around_slots_m': 1.0}}}, 'exactly one'),
    ({'draw': {'positions': {'region': {'x_m': [5.0, 1.0], 'y_m': [0.0, 1.0]}}}}, 'low end'),
    ({'draw': {'physical': {'mass': [1.0, 2.0]}}}, "'mass'"),
    ({'figures': {'phase': ['radio_loss', 'comm_radius_m']}}, "'comm_radius_m' is not a factor"),
    ({'scenario': 'no_such_file.yaml'}, 'scenario'),
]


@pytest.mark.parametrize(('changes', 'fragment'), REFUSALS)
def test_refusals(tmp_path, changes, fragment):
    path = write_study(tmp_path, **changes)
    with pytest.raises(StudyError) as info:
        load_study(path)
    assert str(info.value).startswith(str(path))
    assert fragment in str(info.value)


def test_not_yaml_is_refused(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('name: [unclosed')
    with pytest.raises(StudyError, match='bad.yaml'):
        load_study(path)


def test_cell_labels_name_each_factor():
    assert cell_label({'controller': {'type': 'barrier_qp'}, 'comm_radius_m': 4.0,
                       'radio_loss': 0.1}) == 'barrier_qp rc=4 loss=0.1'
    assert cell_label({}) == 'base'
