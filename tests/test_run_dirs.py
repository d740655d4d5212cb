"""Output directories: two runs never mix, --force clears only a run's output."""

import datetime
import os

import pytest

from formation_trials.run_dirs import MARKER, RunDirError, prepare_run_dir


def test_without_out_each_run_gets_a_fresh_directory_and_latest_points_at_it(tmp_path):
    first = prepare_run_dir(None, scenario_name='swap4', root=tmp_path,
                            now=datetime.datetime(2026, 12, 15, 6, 0, 0))
    second = prepare_run_dir(None, scenario_name='swap4', root=tmp_path,
                             now=datetime.datetime(2026, 12, 15, 6, 0, 1))
    assert first != second and first.is_dir() and second.is_dir()
    assert first.parent == second.parent == tmp_path / 'swap4'
    assert (tmp_path / 'swap4' / 'latest').resolve() == second.resolve()
    assert os.readlink(tmp_path / 'swap4' / 'latest') == second.name


def test_an_explicit_out_must_be_new_or_empty(tmp_path):
    assert prepare_run_dir(tmp_path / 'new' / 'deep', scenario_name='s', root=tmp_path).is_dir()
    empty = tmp_path / 'empty'
    empty.mkdir()
    assert prepare_run_dir(empty, scenario_name='s', root=tmp_path) == empty
    (empty / 'old.csv').write_text('x')
    with pytest.raises(RunDirError, match='not empty .*--force'):
        prepare_run_dir(empty, scenario_name='s', root=tmp_path)
    a_file = tmp_path / 'file'
    a_file.write_text('x')
    with pytest.raises(RunDirError, match='exists and is not a directory'):
        prepare_run_dir(a_file, scenario_name='s', root=tmp_path)


def test_force_clears_a_previous_run_and_nothing_else(tmp_path):
    run = tmp_path / 'run'
    (run / 'bag').mkdir(parents=True)
    (run / 'bag' / 'x.mcap').write_text('x')
    (run / MARKER).write_text('{}')
    assert prepare_run_dir(run, scenario_name='s', root=tmp_path, force=True) == run
    assert list(run.iterdir()) == []
    other = tmp_path / 'home'
    other.mkdir()
    (other / 'thesis.tex').write_text('precious')
    with pytest.raises(RunDirError, match='not a run directory'):
        prepare_run_dir(other, scenario_name='s', root=tmp_path, force=True)
    assert (other / 'thesis.tex').read_text() == 'precious'


@pytest.mark.skipif(os.geteuid() == 0, reason='root writes anywhere')
def test_an_unwritable_place_is_refused(tmp_path):
    locked = tmp_path / 'locked'
    locked.mkdir(mode=0o500)
    with pytest.raises(RunDirError, match='cannot create it'):
        prepare_run_dir(locked / 'out', scenario_name='s', root=tmp_path)


def test_a_place_that_cannot_be_created_is_refused(tmp_path):
    blocker = tmp_path / 'blocker'
    blocker.write_text('x')
    with pytest.raises(RunDirError, match='cannot create it'):
        prepare_run_dir(blocker / 'out', scenario_name='s', root=tmp_path)
