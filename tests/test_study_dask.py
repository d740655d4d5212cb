"""``study --backend dask`` on a real Dask cluster: a LocalCluster of two worker
processes of one thread each, started by the test, which the study reaches through
``DASK_SCHEDULER_ADDRESS`` as it would reach any other cluster. It gives the runs.csv
of the local backend; a worker killed mid-study loses no finished run and the study
completes (the scheduler runs the lost task again); a client stopped mid-study is
completed by ``--resume``, which does not run again what it had finished; a run the
scheduler gives up on stops the study with its error instead of leaving it waiting."""

import concurrent.futures
import contextlib
import logging
import os
import signal
import subprocess
import threading
import time

import dask
import pandas as pd
import pytest
from dask.distributed import Client, KilledWorker, LocalCluster

from formation_studies.programs.study import main
from formation_studies.runner import JOURNAL, WALL_COLUMNS, read_journal
from study_checks import ROOT, write_study

#: The study's runs: 2 radio losses x 5 seeds, 25 s of swap4 at 20 ms each (about
#: 0.6 s of one core a run here), so a run can be caught in the middle.
RUNS = 10


@pytest.fixture(scope='module')
def spec(tmp_path_factory):
    return write_study(tmp_path_factory.mktemp('dask'), seeds={'runs_per_cell': 5},
                       scenario_overrides={'duration_s': 25.0, 'control_period_s': 0.02})


@pytest.fixture(scope='module')
def local_runs(spec, tmp_path_factory):
    """runs.csv of the study on the default backend (loky), wall times aside."""
    out = tmp_path_factory.mktemp('local') / 'out'
    assert main([str(spec), '--out', str(out), '--workers', '2', '--quiet']) == 0
    return runs_without_wall(out)


@contextlib.contextmanager
def local_cluster(monkeypatch, config=None):
    """A LocalCluster of two worker processes (each under a nanny, which restarts it),
    its scheduler made with the dask ``config`` given, a client of the test's own on
    it, and the study pointed at it."""
    with dask.config.set(config or {}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=':0', silence_logs=logging.ERROR)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            monkeypatch.setenv('DASK_SCHEDULER_ADDRESS', cluster.scheduler_address)
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@pytest.fixture
def cluster(monkeypatch):
    with local_cluster(monkeypatch) as client:
        yield client


def runs_without_wall(out):
    return pd.read_csv(out / 'runs.csv').drop(columns=list(WALL_COLUMNS))


def journal_lines(journal):
    return len(journal.read_text().splitlines()) if journal.is_file() else 0


def wait_for(condition, running, timeout=60):
    """Poll ``condition`` until it holds; False if ``running()`` stops first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and running():
        if condition():
            return True
        time.sleep(0.02)
    return False


def in_thread(function, *args):
    """``function(*args)`` in a daemon thread (one a timeout cannot leave blocking
    the interpreter's exit); returns the Future of its result."""
    future = concurrent.futures.Future()

    def run():
        try:
            future.set_result(function(*args))
        except BaseException as err:  # the test reads it from the future
            future.set_exception(err)
    threading.Thread(target=run, daemon=True).start()
    return future


def run_task_counts(dask_scheduler):
    """On the scheduler: ``(computed, suspicious)``: how many times a run_task task was
    computed, and how many times one was on a worker that died while it ran or waited
    there."""
    prefix = dask_scheduler.task_prefixes.get('run_task')
    return (0, 0) if prefix is None else (prefix.state_counts['memory'], prefix.suspicious)


@pytest.mark.timeout(180)
def test_a_study_on_a_dask_cluster_gives_the_runs_of_the_local_backend(
        spec, local_runs, cluster, tmp_path, capsys):
    out = tmp_path / 'out'
    assert main([str(spec), '--out', str(out), '--backend', 'dask', '--quiet']) == 0
    assert runs_without_wall(out).equals(local_runs)
    # Every run went through the cluster's scheduler, none was lost on the way.
    assert cluster.run_on_scheduler(run_task_counts) == (RUNS, 0)


@pytest.mark.timeout(180)
def test_a_worker_killed_mid_study_loses_no_run_and_the_study_completes(
        spec, local_runs, cluster, tmp_path, capsys):
    out = tmp_path / 'out'
    journal = out / JOURNAL
    pids = cluster.run(os.getpid)
    study = in_thread(main, [str(spec), '--out', str(out), '--backend', 'dask', '--quiet'])
    assert wait_for(lambda: journal_lines(journal) >= 1, lambda: not study.done()), \
        'no run finished before the study ended'
    busy = [address for address, keys in cluster.processing().items() if keys]
    assert busy, 'no worker had a run when the first one finished'
    os.kill(pids[busy[0]], signal.SIGKILL)
    finished_before = journal_lines(journal)
    assert study.result(timeout=120) == 0
    assert finished_before < RUNS
    ids = [row['run_id'] for row in read_journal(journal)]
    assert len(ids) == RUNS and len(set(ids)) == RUNS
    assert runs_without_wall(out).equals(local_runs)
    # The dead worker's task was run again elsewhere (every run computed, the lost
    # one at least twice), and its nanny started a new worker process.
    computed, suspicious = cluster.run_on_scheduler(run_task_counts)
    assert computed >= RUNS and suspicious >= 1
    cluster.wait_for_workers(2, timeout=60)
    now = cluster.run(os.getpid)
    assert len(now) == 2 and pids[busy[0]] not in now.values()


@pytest.mark.timeout(180)
def test_a_client_stopped_mid_study_is_completed_by_resume_without_rerunning(
        spec, local_runs, cluster, tmp_path, capsys):
    """The study's client (./scripts/study as a user runs it) killed with SIGKILL:
    it says nothing to the scheduler, the workers still run what it had sent."""
    out = tmp_path / 'out'
    journal = out / JOURNAL
    log = tmp_path / 'study.log'
    with open(log, 'wb') as stream:
        proc = subprocess.Popen([str(ROOT / 'scripts' / 'study'), str(spec), '--out', str(out),
                                 '--backend', 'dask', '--quiet'],
                                stdout=stream, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        started = wait_for(lambda: journal_lines(journal) >= 1, lambda: proc.poll() is None,
                           timeout=90)
        assert proc.poll() is None, f'the study ended before it was stopped:\n{log.read_text()}'
        assert started, 'no run finished in 90 s'
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    text = journal.read_text()
    before = text[:text.rfind('\n') + 1]
    kept = read_journal(journal)
    assert 1 <= len(kept) < RUNS, log.read_text()
    assert not (out / 'runs.csv').exists()
    capsys.readouterr()
    assert main([str(spec), '--out', str(out), '--backend', 'dask', '--quiet', '--resume']) == 0
    assert f'{len(kept)} already done, {RUNS - len(kept)} to run' in capsys.readouterr().err
    assert journal.read_text().startswith(before)
    ids = [row['run_id'] for row in read_journal(journal)]
    assert len(ids) == RUNS and len(set(ids)) == RUNS
    assert runs_without_wall(out).equals(local_runs)


@pytest.mark.timeout(180)
def test_a_run_the_scheduler_gives_up_on_stops_the_study_with_its_error(
        spec, monkeypatch, tmp_path, capsys):
    """With ``allowed-failures: 0`` the first worker death fails its runs: the study
    raises KilledWorker (joblib's Dask backend would wait for them forever), and the
    journal holds the runs that finished, each once."""
    out = tmp_path / 'out'
    journal = out / JOURNAL
    with local_cluster(monkeypatch, {'distributed.scheduler.allowed-failures': 0}) as cluster:
        pids = cluster.run(os.getpid)
        study = in_thread(main, [str(spec), '--out', str(out), '--backend', 'dask', '--quiet'])
        busy = []

        def a_worker_is_busy():
            busy[:] = [address for address, keys in cluster.processing().items() if keys]
            return bool(busy)
        assert wait_for(a_worker_is_busy, lambda: not study.done()), 'no run was started'
        os.kill(pids[busy[0]], signal.SIGKILL)
        with pytest.raises(KilledWorker):
            study.result(timeout=120)
    ids = [row['run_id'] for row in read_journal(journal)]
    assert len(ids) < RUNS and len(set(ids)) == len(ids)
