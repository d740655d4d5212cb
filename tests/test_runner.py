"""One run in a worker and many in parallel: the row of a run, the journal that keeps
every finished row, and runs that give the same row in any process."""

import json

import pytest

from formation_studies.runner import read_journal, run_task, run_tasks
from formation_studies.study_spec import load_study
from formation_studies.tasks import build_tasks
from study_checks import write_study


@pytest.fixture
def tasks(tmp_path):
    return build_tasks(load_study(write_study(tmp_path)))


def test_a_row_holds_the_factors_the_metrics_and_the_three_counts(tasks):
    row = run_task(tasks[0])
    assert row['run_id'] == tasks[0]['run_id'] and row['radio_loss'] == 0.0
    for key in ('min_clearance_m', 'final_position_error_m', 'convergence_time_s',
                'collisions', 'lyapunov_final', 'control_effort', 'wall_time_s'):
        assert key in row
    assert row['control_effort'] > 0.0
    # 1 s is too short for the crossing: not converged, so no success, but no collision.
    assert (row['collided'], row['diverged'], row['converged'], row['success']) == (
        False, False, False, False)


def test_rows_are_the_same_in_parallel_workers_and_in_this_process(tasks, tmp_path):
    journal = tmp_path / 'runs.jsonl'
    parallel = {row['run_id']: row for row in run_tasks(tasks, journal, 2, progress=False)}
    for task in tasks[:2]:
        here = run_task(task)
        there = parallel[task['run_id']]
        assert {k: v for k, v in here.items() if k != 'wall_time_s'} == {
            k: v for k, v in there.items() if k != 'wall_time_s'}


def test_every_finished_row_is_in_the_journal_and_a_cut_last_line_is_dropped(tasks, tmp_path):
    journal = tmp_path / 'runs.jsonl'
    rows = run_tasks(tasks[:3], journal, 1, progress=False)
    assert [row['run_id'] for row in read_journal(journal)] == [row['run_id'] for row in rows]
    with open(journal, 'a', encoding='utf-8') as handle:
        handle.write(json.dumps(rows[0])[:40])
    assert len(read_journal(journal)) == 3
    assert read_journal(tmp_path / 'none.jsonl') == []
