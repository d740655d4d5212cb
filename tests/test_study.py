"""``study`` end to end on a tiny study: every output written, the summary with an
interval for every cell, the same runs.csv from a second run (wall times aside), a
resumed study that runs only what its journal lacks, and Ctrl-C."""

import os
import signal
import subprocess
import sys
import time

import pandas as pd

from formation_studies.programs.study import main
from formation_studies.runner import JOURNAL, WALL_COLUMNS, read_journal
from study_checks import write_study

OUTPUTS = ('study.json', 'runs.jsonl', 'runs.csv', 'runs.parquet', 'summary.csv', 'paired.csv',
           'report.md', 'failed_runs.sh', 'success_vs_comm_radius_m.png', 'success_vs_radio_loss.png',
           'min_clearance_m_by_cell.png', 'convergence_time_s_by_cell.png',
           'phase_comm_radius_m_x_radio_loss.png', 'agent_rates_vs_comm_radius_m.png',
           'agent_rates_vs_radio_loss.png', 'min_pair_distance_m_by_cell.png')


def tiny(tmp_path):
    return write_study(tmp_path, grid={'controller': ['do_backstepping', 'barrier_qp'],
                                       'comm_radius_m': [5.0, 8.0], 'radio_loss': [0.0, 0.2]},
                       seeds={'runs_per_cell': 2})


def runs_without_wall(out):
    return pd.read_csv(out / 'runs.csv').drop(columns=list(WALL_COLUMNS))


def test_a_tiny_study_writes_everything_and_twice_the_same(tmp_path, capsys):
    spec = tiny(tmp_path)
    assert main([str(spec), '--out', str(tmp_path / 'a'), '--workers', '2', '--quiet']) == 0
    out = tmp_path / 'a'
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    runs = pd.read_csv(out / 'runs.csv')
    assert len(runs) == 16 and set(runs['controller']) == {'do_backstepping', 'barrier_qp'}
    parquet = pd.read_parquet(out / 'runs.parquet')
    assert list(parquet.columns) == list(runs.columns)
    for column in ('run_id', 'seed', 'success', 'min_clearance_m', 'final_position_error_m'):
        assert parquet[column].tolist() == runs[column].tolist()
    summary = pd.read_csv(out / 'summary.csv')
    assert len(summary) == 8
    assert summary[['success_low', 'success_high']].notna().all().all()
    assert (summary['success_low'] <= summary['success_rate']).all()
    # 1 s is too short for the crossing: every run fails, and each has a scenario file.
    assert len(list((out / 'failed').glob('*.yaml'))) == 16
    report = (out / 'report.md').read_text()
    assert 'phase_comm_radius_m_x_radio_loss.png' in report
    # The per-agent figures: no run got there in 1 s, so no agent finished, in any cell.
    assert (runs['agents'] == 4).all() and (runs['agents_finished'] == 0).all()
    assert (summary['agent_finish_rate'] == 0.0).all()
    assert (summary['agent_safe_low'] <= summary['agent_safe_rate']).all()
    assert '## Per agent' in report and 'agent_rates_vs_radio_loss.png' in report
    assert main([str(spec), '--out', str(tmp_path / 'b'), '--workers', '1', '--quiet']) == 0
    assert runs_without_wall(tmp_path / 'b').equals(runs_without_wall(out))


def test_resume_runs_only_what_the_journal_lacks(tmp_path, capsys):
    spec = write_study(tmp_path)
    out = tmp_path / 'out'
    assert main([str(spec), '--out', str(out), '--workers', '1', '--quiet']) == 0
    whole = runs_without_wall(out)
    # As after a Ctrl-C: three rows finished, the fourth cut short mid-line.
    lines = (out / JOURNAL).read_text().splitlines(keepends=True)
    (out / JOURNAL).write_text(''.join(lines[:3]) + lines[3][:25])
    (out / 'runs.csv').unlink()
    capsys.readouterr()
    assert main([str(spec), '--out', str(out), '--workers', '1', '--quiet']) == 2
    assert 'not empty' in capsys.readouterr().err
    assert main([str(spec), '--out', str(out), '--workers', '1', '--quiet', '--resume']) == 0
    assert '3 already done, 1 to run' in capsys.readouterr().err
    assert runs_without_wall(out).equals(whole)


def test_a_changed_study_does_not_resume_and_a_bad_one_is_refused(tmp_path, capsys):
    out = tmp_path / 'out'
    assert main([str(write_study(tmp_path)), '--out', str(out), '--quiet']) == 0
    changed = write_study(tmp_path, seeds={'runs_per_cell': 3})
    assert main([str(changed), '--out', str(out), '--resume', '--quiet']) == 2
    assert 'differs' in capsys.readouterr().err
    bad = write_study(tmp_path, name='bad', grid={'radio_loss': [2.0]})
    assert main([str(bad), '--out', str(tmp_path / 'new'), '--quiet']) == 2
    assert 'grid.radio_loss[0]' in capsys.readouterr().err


def test_ctrl_c_keeps_every_finished_run_and_resume_completes_the_study(tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C: exit 130, the
    journal holds whole rows only, and --resume ends with the runs.csv of a study
    that was never interrupted."""
    spec = write_study(tmp_path, seeds={'runs_per_cell': 12},
                       scenario_overrides={'duration_s': 4.0, 'control_period_s': 0.02})
    out = tmp_path / 'out'
    command = [sys.executable, '-m', 'formation_studies.programs.study', str(spec), '--out',
               str(out), '--workers', '2', '--quiet']
    # SIGINT as a terminal leaves it: a suite started in the background (`cmd &`) hands
    # its children SIGINT ignored, and Python then never raises KeyboardInterrupt.
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    journal = out / JOURNAL
    deadline = time.monotonic() + 50
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and len(journal.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, 'the study ended before it could be interrupted'
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=30) == 130, proc.stderr.read().decode()[-2000:]
    proc.stderr.close()
    kept = read_journal(journal)
    assert 2 <= len(kept) < 24
    assert not (out / 'runs.csv').exists()
    assert main([str(spec), '--out', str(out), '--workers', '2', '--quiet', '--resume']) == 0
    assert main([str(spec), '--out', str(tmp_path / 'whole'), '--workers', '2', '--quiet']) == 0
    assert runs_without_wall(out).equals(runs_without_wall(tmp_path / 'whole'))
