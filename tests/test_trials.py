"""Real trials of a study's seeds: ``--distributed 1`` runs a lockstep trial that
equals its centralized run, ``--live 1`` a realtime one whose success rate is shown
beside the simulated."""

import pandas as pd
import pytest

from formation_studies.trials import trial_tasks
from study_checks import write_study


def test_the_first_seeds_of_every_cell_are_taken():
    tasks = [{'cell': c, 'seed': s, 'run_id': f'{c}-{s}'} for c in (1, 0) for s in (2, 0, 1)]
    assert [t['run_id'] for t in trial_tasks(tasks, 2)] == ['0-0', '0-1', '1-0', '1-1']
    assert trial_tasks(tasks, 0) == []


@pytest.mark.live
@pytest.mark.slow
def test_a_lockstep_and_a_realtime_trial_of_a_tiny_study(ros_processes, tmp_path):
    # The realtime-safe realization: the single-rate law diverged live in a suite run.
    spec = write_study(tmp_path, grid={'radio_loss': [0.2]}, seeds={'runs_per_cell': 1},
                       scenario_overrides={'duration_s': 1.0, 'control_period_s': 0.02,
                                           'torque_loop': {'at': 'robot', 'period_s': 0.001},
                                           'neighbour_prediction': True})
    out = tmp_path / 'study'
    result = ros_processes.run_module(
        'formation_studies.programs.study', str(spec), '--out', str(out), '--workers', '1',
        '--quiet', '--distributed', '1', '--live', '1', timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]
    trials = pd.read_csv(out / 'trials.csv')
    assert sorted(trials['mode']) == ['lockstep', 'realtime']
    # The live trial is the law's at the rate the suite leaves it, or says the machine
    # could not keep real time (exit 4, issue 24): the study records either as it came.
    lockstep_status, live_status = trials.sort_values('mode')['exit_status'].tolist()
    assert lockstep_status == 0
    live = trials[trials['mode'] == 'realtime'].iloc[0]
    assert live_status == 0 or (live_status == 4 and 'could not keep real time' in live['error'])
    lockstep = trials[trials['mode'] == 'lockstep'].iloc[0]
    assert lockstep['difference_m'] <= 1e-6
    report = (out / 'report.md').read_text()
    assert '(equal to the centralized simulation)' in report
    assert '| live | simulated |' in report
