"""Fixtures for tests that start ROS processes (a domain of their own, localhost-only
discovery, an rclpy context for the test itself, processes ended by PID) and the data
several test files share: swap4 as plain data and a bag of its simulation."""

import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from trial_checks import SCENARIOS, short_scenario, write_bag_of_simulation


#: The ROS_DOMAIN_IDs each xdist worker draws its tests' domains from.
_WORKER_DOMAINS = {'gw0': (101, 151), 'gw1': (151, 201)}


#: What a realtime trial that the machine starved says (exit 4, issue 24).
STARVED_WORDS = 'STARVED: could not keep real time'


def pytest_collection_modifyitems(items):
    """The live tests share one xdist group, so they run one at a time on one worker
    (with ``--dist loadgroup``) while the other runs the rest: a live test has the
    busy core beside it that it must pass with, never two.

    A test that failed because its realtime trial said the machine could not keep real
    time (the other worker's test, a build beside the suite) is run again, at most
    twice, and only then: the trial's result was the machine's, not the law's, and the
    runner said so. Every other failure stands at once."""
    for item in items:
        if item.get_closest_marker('live'):
            item.add_marker(pytest.mark.xdist_group('live'))
        item.add_marker(pytest.mark.flaky(reruns=2, only_rerun=[STARVED_WORDS]))


class RosProcesses:
    """Starts executables the way ``ros2 run`` does and ends every one of them."""

    def __init__(self, env, log_dir):
        self.env = env
        self.log_dir = log_dir
        self.procs = []

    def start(self, package, executable, *ros_args):
        from ament_index_python.packages import get_package_prefix
        path = Path(get_package_prefix(package)) / 'lib' / package / executable
        log = open(self.log_dir / f'{executable}-{len(self.procs)}.log', 'w')
        proc = subprocess.Popen([str(path), '--ros-args', *ros_args], env=self.env,
                                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self.procs.append((proc, log))
        return proc

    def start_module(self, module, *args):
        """Start ``python -m module args`` in the background (ended like the others);
        its output goes to the file ``proc.log_path``."""
        path = self.log_dir / f'{module.rpartition(".")[2]}-{len(self.procs)}.log'
        log = open(path, 'w')
        proc = subprocess.Popen([sys.executable, '-m', module, *args], env=self.env, stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        proc.log_path = path
        self.procs.append((proc, log))
        return proc

    def run_module(self, module, *args, timeout):
        """Run ``python -m module args`` to completion in the test's ROS environment."""
        return subprocess.run([sys.executable, '-m', module, *args], env=self.env,
                              capture_output=True, text=True, timeout=timeout, check=False)

    def stop_all(self):
        for proc, _ in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        codes = []
        for proc, log in self.procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            log.close()
            codes.append(proc.returncode)
        return codes


@pytest.fixture
def ros_domain(monkeypatch, worker_id):
    """A ROS_DOMAIN_ID for this test alone, and localhost-only discovery: drawn from
    domains of this xdist worker's own (101-150 for gw0, 151-200 for gw1, 101-200
    without xdist), clear of 1-100, where the runner draws the domains of the trials
    that are given none (a study's trials)."""
    low, high = _WORKER_DOMAINS.get(worker_id, (101, 201))
    domain = random.Random(os.getpid() * 7919 + id(monkeypatch)).randrange(low, high)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    return domain


@pytest.fixture
def ros_processes(ros_domain, tmp_path):
    """Start ROS executables; every one is ended (by PID) when the test ends."""
    procs = RosProcesses(dict(os.environ), tmp_path)
    yield procs
    procs.stop_all()


@pytest.fixture
def ros_node(ros_domain):
    """An rclpy node of the test's own, on its own context, and an executor for it."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = rclpy.create_node('test_probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.fixture
def swap4():
    """The swap4 scenario as plain data, a fresh copy for each test to edit."""
    with open(SCENARIOS / 'swap4.yaml', encoding='utf-8') as stream:
        return yaml.safe_load(stream)


@pytest.fixture(scope='session')
def simulated_bag(tmp_path_factory):
    """``(bag directory, scenario path, Trace)``: a bag of 1 s of swap4's simulation."""
    tmp = tmp_path_factory.mktemp('simbag')
    scenario_path = short_scenario(tmp)
    trace = write_bag_of_simulation(tmp / 'bag', scenario_path)
    return tmp / 'bag', scenario_path, trace


@pytest.fixture(scope='session')
def jit():
    """``jit(kernel)``: the kernel compiled by numba (formation_lab.jit.compiled), once
    per session."""
    from formation_lab.jit import compiled
    done = {}

    def get(fn):
        if fn not in done:
            done[fn] = compiled(fn)
        return done[fn]
    return get
