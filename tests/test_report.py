"""What a finished study writes: each failed run's scenario file and the command that
reruns it alone, which gives that run's metrics again."""

import json
import shlex

import pytest

from formation_studies.report import RERUN_FILE, write_outputs
from formation_studies.runner import run_task
from formation_studies.study_spec import load_study
from formation_studies.tasks import build_tasks, factor_columns
from formation_trials.programs.simulate import main as simulate_main
from study_checks import write_study


def test_the_rerun_command_of_a_failed_run_reproduces_it(tmp_path):
    study = load_study(write_study(tmp_path, grid={'radio_loss': [0.2]},
                                   seeds={'runs_per_cell': 1}))
    tasks = build_tasks(study)
    rows = [run_task(task) for task in tasks]
    out = tmp_path / 'study'
    out.mkdir()
    runs, summary = write_outputs(study, tasks, rows, factor_columns(study), out)
    assert not runs['success'].any()
    commands = [line for line in (out / RERUN_FILE).read_text().splitlines()
                if not line.startswith('#')]
    assert len(commands) == 1
    words = shlex.split(commands[0])
    assert words[0] == './scripts/simulate'
    assert simulate_main([*words[1:], '--quiet']) == 0
    rerun = json.loads((out / 'rerun' / tasks[0]['run_id'] / 'metrics.json').read_text())
    for key in ('min_clearance_m', 'final_position_error_m', 'lyapunov_final'):
        assert rerun[key] == pytest.approx(rows[0][key], abs=0.0)
    assert f'`{tasks[0]["run_id"]}`' in (out / 'report.md').read_text()
