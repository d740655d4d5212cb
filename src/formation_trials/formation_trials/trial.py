"""One distributed trial, end to end: :class:`TrialRunner`.

Starts every node of the trial as its own process, as ``ros2 run`` does (the reference
generator, the range relay, each robot's dynamics node and controller, in lockstep the
clock owner), with parameters from the scenario, or several nodes per process in
``trial_container`` processes (:mod:`formation_trials.processes`). It configures them
(:mod:`formation_tools.lifecycle_client`), waits until every topic has the publishers
and subscribers it needs and every node says its inputs matched them
(:func:`formation_trials.trial_plan.wait_for_matching`), activates them (the reference
generator and the clock last, so the trial's time starts only when everything is
active), follows what the nodes publish (:class:`formation_trials.observer.TrialObserver`),
prints a progress line, stops every process, and writes the outputs the centralized
simulation writes (the command line: :mod:`formation_trials.programs.run`). A realtime
trial of the single-rate law, or without ``neighbour_prediction``, starts with a
warning (:func:`formation_trials.trial_plan.realization_warning`).

A process that dies is reported at once, with its name and exit code. In lockstep the
trial ends there (time cannot advance without it); in realtime it goes on to its end, so
that what the others did about it is recorded; the outputs are written either way. A
lockstep period that does not complete is caught by the clock owner's watchdog
(``stall_timeout_s``), whose report (:func:`formation_trials.stalls.stall_report`) names
the silent node; the runner ends the trial on it. With the collision monitor (default in
realtime, :mod:`formation_safety.node`) the runner follows its state and says each stop
once (``provenance.json``: ``safety_stops``); with ``hosts``, each robot's nodes run on
a host of their own (:mod:`formation_trials.hosts`; ``provenance.json``: ``hosts``).

Exit status (:meth:`TrialRunner.run`): decided once, after the processes stopped and
before any output is written (:mod:`formation_trials.exit_status`), so
``provenance.json`` holds the status the process exits with.
"""

import os
import shutil
import sys
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from formation_interfaces.msg import MonitorState
from lifecycle_msgs.msg import Transition
from rclpy.node import Node

from formation_trials.container import hosted_nodes
from formation_trials.domains import DomainError, claim_domain
from formation_common import names
from formation_tools.lifecycle_client import LifecycleClients, TransitionFailed, change_states
from formation_trials.params import plants_refusal, write_params_file
from formation_trials.run_dirs import MARKER
from formation_trials.stalls import own_stops, stall_report
from formation_trials.periods import ROW_LAG_S, build_trace, divergence
from formation_trials.realtime_watch import RateBound
from formation_trials.processes import ToolProcess, activation_groups, dump_stacks, \
    enclave_path, stop_processes, tail, trial_nodes
from formation_trials.markers import write_markers_params
from formation_trials.observer import TrialObserver
from formation_trials.trial_plan import (REALTIME_SETTLE_S, MatchingReports,
                                         expected_endpoints, realization_warning,
                                         spin_until, wait_for_endpoints, wait_for_matching)
from formation_trials.recorder import STOP_S, report_bag, write_recorder_params
from formation_lab.scenario import ScenarioError, load_scenario
from formation_trials.exit_status import EXIT_FAILURE, EXIT_SCENARIO, TrialOutcome, \
    exit_status, finished
from formation_trials.hosts import HostsError, TrialHosts, hosts_refusal
from formation_trials.outputs import progress_line, summary_line, trial_metrics, \
    write_provenance, write_trial_outputs
from formation_safety.stops import MonitorSettings
from formation_common.codecs import stops_of_state
from formation_common.executor import init_with_stop_flag, make_executor
from formation_common.lifecycle import quiet_subscription
from formation_common.qos import DIAGNOSTICS_QOS, STOP_QOS

#: Measured on this project's Fast DDS: on LOCALHOST discovery a lockstep trial of 36
#: participants started, one of 37 stalled at t = 0, the same 37 with --network started.
LOCALHOST_PARTICIPANTS = 36
#: The most messages the runner takes in one pass of its loop (then it checks again).
BATCH = 500
#: How long the runner waits for every endpoint the trial needs [s] (for external
#: plants, which somebody else starts, longer), then for the nodes' inputs to match.
DISCOVERY_WAIT_S, PLANT_WAIT_S, MATCH_WAIT_S = 30.0, 120.0, 3.0


class TrialFailure(Exception):
    """The trial could not run to its end; the message says which node and why."""


class TrialRunner:
    """Runs one trial; see the module docstring.

    Parameters
    ----------
    scenario_path : Path
    out_dir : Path
    mode : {'lockstep', 'realtime'}
    relay : dict, optional
        Range-relay parameters (delay_s, loss_probability, seed).
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` of the trial; default: ``ROS_DOMAIN_ID`` if set, else one
        drawn for this trial, so parallel trials on one machine do not meet.
    network : bool
        Open discovery to other machines (default: localhost only).
    stall_timeout_s : float
        Lockstep: wall seconds without a complete period before the clock owner
        names the silent node and the trial ends (the runner itself gives up 20 s
        later, should the clock owner be the silent one).
    processes : {'per-node', 'one'} or int
        How the nodes are spread over processes
        (:func:`formation_trials.processes.trial_nodes`).
    remote_robots : sequence of int
        Robots whose nodes run in processes started elsewhere (another machine,
        ``trial_container`` with the same params file): the runner waits for them,
        drives their lifecycles and records them, but neither starts nor stops them.
    enclave_prefix : str, optional
        SROS2: start every process with ``--enclave <prefix>/<its name>`` and the
        runner with ``<prefix>/trial_runner`` (:func:`formation_trials.processes.enclaves`).
    record : bool
        Record every topic of the trial to the bag ``out_dir/bag``.
    markers : bool
        Publish ``/trial/markers`` (MarkerArray) for RViz or Foxglove.
    collision_monitor : bool or formation_safety.stops.MonitorSettings, optional
        Start the collision monitor (True: with its default thresholds); default: in
        realtime only (lockstep equals the centralized simulation bit for bit).
    plants : {'sim', 'external'}
        The project's dynamics nodes, or plants started elsewhere, each driven by a
        ``robot_side`` node it starts (:mod:`formation_robot.node`), waiting up to
        :data:`PLANT_WAIT_S` for each robot's ``odom`` and effort subscriber.
    rate_bound : formation_trials.realtime_watch.RateBound (realtime: below it, exit 4)
    hosts : {'multicast', 'server'}, optional
        Each robot on a host of its own, discovering so (:mod:`formation_trials.hosts`).
    """

    def __init__(self, scenario_path, out_dir, mode='lockstep', relay=None, domain_id=None,
                 network=False, stall_timeout_s=10.0, progress=True, processes='per-node',
                 remote_robots=(), enclave_prefix=None, record=True, markers=False,
                 collision_monitor=None, plants='sim', rate_bound=RateBound(), hosts=None):
        self.scenario_path = Path(scenario_path)
        self.scenario = load_scenario(self.scenario_path)
        refused = (plants_refusal(self.scenario, mode, plants, processes, remote_robots)
                   or hosts_refusal(hosts, processes, remote_robots))
        if refused:
            raise ScenarioError(refused)
        self.plants = plants
        self.rate_bound = rate_bound
        self.out_dir = Path(out_dir)
        self.mode = mode
        self.relay = {'delay_s': 0.0, 'loss_probability': 0.0, 'seed': 0, **(relay or {})}
        env_domain = os.environ.get('ROS_DOMAIN_ID')
        #: The domain asked for (None: draw a free one); claimed when the trial runs.
        self.requested_domain = domain_id if domain_id is not None else (env_domain or None)
        self.domain_id = None
        self.network = network
        self.stall_timeout_s = stall_timeout_s
        self.progress = progress
        self.processes = processes
        unknown = sorted(set(remote_robots) - {spec.id for spec in self.scenario.robots})
        if unknown:
            raise ScenarioError(f'remote robots {unknown} are not in the scenario')
        self.remote_robots = sorted(remote_robots)
        self.enclave_prefix = enclave_prefix
        if collision_monitor is None:
            collision_monitor = mode == 'realtime'
        #: The collision monitor's thresholds, or None when it does not run.
        self.monitor = (MonitorSettings() if collision_monitor is True
                        else collision_monitor or None)
        self.nodes = trial_nodes(self.scenario, mode, processes, self.remote_robots,
                                 self.monitor is not None, plants)
        self.record = record
        if record:
            self.nodes.insert(0, ToolProcess('trial_recorder', self.out_dir / 'recorder.yaml',
                                             stop_s=STOP_S))
        self.markers = markers
        if markers:
            self.nodes.insert(0, ToolProcess('trial_markers', self.out_dir / 'markers.yaml'))
        self.hosts = None if hosts is None else TrialHosts(
            hosts, self.nodes, [spec.id for spec in self.scenario.robots], sys.prefix)
        self.died = []
        self._node = None
        self._stall = None
        self._activating = None
        self.stops, self._matching = {}, MatchingReports()

    def _say(self, text):
        print(f'trial: {text}', file=sys.stderr, flush=True)

    def _environment(self):
        env = dict(os.environ)
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        if self.network:
            env.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)
        else:
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env.pop('ROS_LOCALHOST_ONLY', None)
        return env if self.hosts is None else {**env, **self.hosts.environment(False)}

    def run(self, command_line=None):
        """Run the trial to its end; return the exit status.

        The trial's ROS_DOMAIN_ID is claimed for as long as it runs
        (:mod:`formation_trials.domains`); one that a trial running on this machine
        holds gives :data:`EXIT_SCENARIO` and one line.
        """
        try:
            claim = claim_domain(self.requested_domain)
        except DomainError as err:
            self._say(str(err))
            return EXIT_SCENARIO
        self.domain_id = claim.domain_id
        try:
            return self._run(command_line or ['trial'])
        finally:
            claim.release()

    def write_params_files(self, command_line):
        """The run marker (unfinished), ``params.yaml`` and the tools' params files,
        where the processes read them; the path of ``params.yaml``."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        # Written first, and again at the end: a run that did not finish says so.
        write_provenance(self.out_dir / MARKER, command_line=command_line, mode=self.mode,
                         extra={'ros_domain_id': self.domain_id, 'relay': self.relay,
                                'finished': False})
        params_file = self.out_dir / 'params.yaml'
        write_params_file(self.scenario, params_file, self.mode, self.relay,
                          self.stall_timeout_s if self.mode == 'lockstep' else None, self.monitor,
                          with_monitor=self.monitor is not None, plants=self.plants)
        if self.record:
            # Like the other outputs, the bag of an earlier run into DIR is replaced.
            shutil.rmtree(self.out_dir / 'bag', ignore_errors=True)
            write_recorder_params(
                self.out_dir / 'recorder.yaml', self.out_dir / 'bag', self.scenario, self.mode,
                self.scenario_path.resolve(), params_file.resolve(),
                ' '.join(command_line or ['trial']),
                {'ros_domain_id': self.domain_id, 'relay': self.relay, 'plants': self.plants},
                self.monitor is not None, self.plants)
        if self.markers:
            write_markers_params(self.out_dir / 'markers.yaml', self.scenario_path.resolve())
        return params_file

    def _run(self, command_line):
        params_file = self.write_params_files(command_line)
        log_dir = self.out_dir / 'logs'
        log_dir.mkdir(exist_ok=True)
        env = self._environment()
        # The runner's own participant reads its discovery settings from the environment.
        for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY'):
            if key in env:
                os.environ[key] = env[key]
            else:
                os.environ.pop(key, None)
        if self.hosts is not None:
            try:
                self.hosts.start(self.domain_id, log_dir)
            except HostsError as err:
                self._say(f'FAILED: hosts of their own: {err}')
                return EXIT_FAILURE
            os.environ.update(self.hosts.environment())
        self._say(f'{self.scenario.name}: {len(self.scenario.robots)} robots, {self.mode}, '
                  f'ROS_DOMAIN_ID={self.domain_id}, {len(self.nodes)} processes, logs in {log_dir}'
                  + (f'; robots {self.remote_robots} run elsewhere' if self.remote_robots else '')
                  + ('; external plants: waiting for each robot\'s odom' if
                     self.plants == 'external' else '')
                  + (f'; collision monitor: clearance {self.monitor.clearance_m:g} m, odometry '
                     f'timeout {self.monitor.odom_timeout_s:g} s' if self.monitor else ''))
        warning = realization_warning(self.scenario, self.mode)
        if warning:
            self._say(f'WARNING: {warning}')
        if not self.network and len(self.nodes) + 1 > LOCALHOST_PARTICIPANTS:
            self._say(f'WARNING: {len(self.nodes) + 1} DDS participants with localhost-only '
                      f'discovery; beyond {LOCALHOST_PARTICIPANTS} some never match here (the '
                      'trial then stalls at t = 0): use --processes K (fewer processes) or '
                      '--network')
        init_args = None
        if self.enclave_prefix:
            init_args = ['trial', '--ros-args', '--enclave',
                         enclave_path(self.enclave_prefix, names.RUNNER_NODE)]
        # SIGINT and SIGTERM only raise a flag, turned into KeyboardInterrupt where the
        # runner checks its processes.
        self._signalled = init_with_stop_flag(init_args)
        node = Node(names.RUNNER_NODE)
        self._executor = make_executor()
        self._executor.add_node(node)
        self._lifecycle = LifecycleClients(node, self._executor)
        failure = diverged = observer = None
        interrupted = False
        self._rows = 0
        start_wall = time.monotonic()
        try:
            for proc in self.nodes:
                proc.start(params_file, env, log_dir, self.enclave_prefix)
            observer = TrialObserver(node, self.scenario, self._say, self.mode, self.plants,
                                     self.rate_bound)
            quiet_subscription(node, DiagnosticArray, names.DIAGNOSTICS.name, self._on_diagnostics,
                               DIAGNOSTICS_QOS)
            quiet_subscription(node, MonitorState, names.MONITOR_STATE.name, self._on_stops,
                               STOP_QOS)
            hosted = [(proc, exe, fqn) for proc in self.nodes for exe, fqn in proc.hosted]
            hosted += [(None, exe, fqn) for exe, fqn in
                       hosted_nodes(self.remote_robots, robots=self.scenario.robot_names)]
            self._transition_all(node, Transition.TRANSITION_CONFIGURE, 'configure', hosted)
            self._wait_for_discovery(
                node, PLANT_WAIT_S if self.plants == 'external' else DISCOVERY_WAIT_S, hosted)
            # Realtime: no node's trial time, which starts at its activation, runs ahead.
            self._activating = time.monotonic()
            for group in activation_groups(hosted):
                self._transition_all(node, Transition.TRANSITION_ACTIVATE, 'activate', group)
            start_wall = time.monotonic()
            diverged = self._monitor(node, observer)
            observer.last_look()
            if self.died:
                self._say(f'the trial ran to its end without {", ".join(self.died)}')
        except TrialFailure as err:
            self._say(f'FAILED: {err}')
            failure = str(err)
        except KeyboardInterrupt:
            self._say('interrupted')
            interrupted = True
        finally:
            wall = time.monotonic() - start_wall
            unclean_stop = stop_processes(self.nodes, self._say)
            if self.hosts is not None:
                self.hosts.stop()
            self._node = node
        # Whatever ended the trial, what was recorded up to there is written.
        trace = metrics = None
        dead = [fqn for proc in self.nodes if proc.label in self.died for _, fqn in proc.hosted]
        starved = observer and observer.starved(wall, failure is None and not interrupted, dead)
        timing = {} if observer is None else {'timing': observer.timing(wall)}
        if self._rows > 0:
            trace = build_trace(observer, self._rows, diverged)
            metrics = trial_metrics(trace, timing)
        status = exit_status(TrialOutcome(
            interrupted=interrupted, failure=failure, died=tuple(self.died),
            unclean_stop=unclean_stop, diverged=diverged,
            unsafe=None if observer is None else observer.unsafe, stops=dict(self.stops),
            collisions=metrics['collisions'] if metrics else 0,
            starved=starved))
        if self.stops:
            self._say(f'STOPPED (the result is not the law\'s): {", ".join(sorted(self.stops))}')
        if observer is not None:
            self._write_outputs(trace, metrics or timing, command_line, wall, status, observer)
        return status

    def close(self):
        """Destroy the runner's node, after :meth:`run` wrote every output: that can
        deadlock in rclpy (ros2/rclpy#1722), so the command line bounds it."""
        if self._node is not None:
            self._executor.shutdown()
            self._node.destroy_node()
            self._node = None
        rclpy.try_shutdown()

    def _write_outputs(self, trace, metrics, command_line, wall, status, observer):
        """Every output; before the first row (``trace`` None) ``metrics.json`` holds
        the timing only, and ``provenance.json`` says why."""
        write_trial_outputs(
            trace, metrics, self.scenario_path, self.out_dir,
            command_line=command_line or ['trial'], mode=self.mode,
            extra={'wall_time_s': wall, 'ros_domain_id': self.domain_id, 'relay': self.relay,
                   'finished': finished(status), 'exit_status': status,
                   'processes': len(self.nodes), 'process_layout': self.processes,
                   'plants': self.plants,
                   'remote_robots': self.remote_robots, 'died': self.died,
                   'runner_refused': dict(sorted(observer.refused.items())),
                   'second_publishers': observer.second_publishers,
                   'safety_stops': self.stops,
                   'hosts': self.hosts.records() if self.hosts is not None else []})
        if trace is None:
            self._say(f'ended before its first sample; timing in {self.out_dir / "metrics.json"}')
            return
        self._say(summary_line(trace, metrics, wall))
        self._say(f'metrics, samples and plots in {self.out_dir}')
        if self.record:
            report_bag(self.out_dir / 'bag', self._say)
        if metrics['collisions']:
            self._say(f'{metrics["collisions"]} COLLISION samples')

    def _transition_all(self, node, transition, label, hosted, timeout=30.0):
        """``hosted``: the ``(process, executable, fully qualified name)`` to change."""
        try:
            change_states(node, self._executor, [fqn for _, _, fqn in hosted], transition, timeout,
                          waiting=self._check_processes, clients=self._lifecycle)
        except TransitionFailed as err:
            proc = next(p for p, _, fqn in hosted if fqn == err.fqn)
            if proc is None:
                raise TrialFailure(f'{err.fqn} (started elsewhere) could not {label}: '
                                   f'{err.reason}') from None
            raise TrialFailure(f'{err.fqn} could not {label}: {err.reason} '
                               f'(log: {proc.log_path}):\n' + tail(proc.log_path)) from None

    def _wait_for_discovery(self, node, timeout, hosted):
        short = wait_for_endpoints(node, self._executor, expected_endpoints(
            self.scenario, self.mode, self.record, self.monitor is not None, self.plants),
            timeout, self._check_processes)
        if short:
            raise TrialFailure(f'discovery incomplete after {timeout:g} s: {short}')
        short = wait_for_matching(self._matching, node, self._executor,
                                  [fqn for _, _, fqn in hosted] + [f'/{names.RECORDER_NODE}']
                                  * self.record, MATCH_WAIT_S, self._check_processes)
        if short:
            self._say(f'starting with inputs not matched after {MATCH_WAIT_S:g} s: {short}')
        if self.mode == 'realtime':
            spin_until(self._executor, REALTIME_SETTLE_S, self._check_processes,
                       lambda: False)

    def _check_processes(self, running=False):
        """Report a process that died; raise unless the trial is ``running`` in realtime
        (KeyboardInterrupt once the runner was told to stop: SIGINT, SIGTERM)."""
        if self._signalled:
            raise KeyboardInterrupt
        for proc in self.nodes:
            code = proc.popen.poll()
            if code is None or proc.reported:
                continue
            text = (f'process {proc.label} exited with code {code} (log: {proc.log_path}):\n'
                    + tail(proc.log_path))
            if not (running and self.mode == 'realtime'):
                raise TrialFailure(text)
            proc.reported = True
            self.died.append(proc.label)
            self._say(f'{text}the realtime trial goes on without it')

    def _on_diagnostics(self, msg):
        self._matching.take(msg)
        report = stall_report(msg)
        if report is not None:
            self._stall = report
        for key, reason in own_stops(msg).items():
            if key not in self.stops:
                self.stops[key] = reason
                self._say(f'STOP {key}: {reason}')

    def _on_stops(self, msg):
        for key, reason in stops_of_state(msg).items():
            if key not in self.stops:
                self.stops[key] = reason
                self._say(f'STOP {key}: {reason} (collision monitor)')

    def _monitor(self, node, observer):
        sc = self.scenario
        n_rows = sc.n_periods + 1
        every = max(1, round(10.0 / sc.control_period_s))
        limits = sc.divergence
        printed = -1
        last_progress = time.monotonic()
        start = time.monotonic()
        while self._rows < n_rows and observer.unsafe is None:
            rows = self._rows
            self._spin_ready(observer)
            self._check_processes(running=True)
            if observer.unsafe is not None:  # before a stall its stranger may cause
                break
            if self.mode == 'lockstep':
                while rows < n_rows and observer.complete(rows):
                    rows += 1
                    last_progress = time.monotonic()
                self._rows = rows
                observer.now_s = rows * sc.control_period_s
                if self._stall is not None:
                    dump_stacks([proc for proc in self.nodes
                                 if self._stall.blames([fqn for _, fqn in proc.hosted])],
                                'silent in the stall', self._say)
                    raise TrialFailure(self._stall.message)
                if time.monotonic() - last_progress > self.stall_timeout_s + 20.0:
                    raise TrialFailure(f'lockstep stalled at t = '
                                       f'{rows * sc.control_period_s:.3f} s: nothing from '
                                       f'{", ".join(observer.missing(rows))} for '
                                       f'{self.stall_timeout_s + 20.0:g} s, and no word from '
                                       f'/{names.CLOCK_NODE}')
            else:
                observer.now_s = time.monotonic() - self._activating
                now = observer.trial_now()
                while (rows < n_rows
                       and now >= rows * sc.control_period_s + ROW_LAG_S and observer.sample_row(rows)):
                    rows += 1
                if observer.watch.check(now):
                    self._say(f'STARVED: {observer.watch.starved}')
                    self._rows = rows
                    return None
            shown = (rows - 1) // every * every
            if self.progress and rows and shown > printed:
                printed = shown
                self._say(progress_line(observer, shown, time.monotonic() - start))
            self._rows = rows
            diverged = divergence(observer, rows - 1, limits) if rows else None
            if diverged:
                self._say(f'DIVERGED: robot {diverged["robot"]} at t = {diverged["t_s"]:.3f} s: '
                          f'{diverged["reason"]}')
                return diverged
        return None

    def _spin_ready(self, observer):
        """Wait up to 20 ms for a message, then take every one waiting (one per pass
        fell a second behind 4 realtime robots on a loaded machine, ~650 messages/s)."""
        self._executor.spin_once(timeout_sec=0.02)
        for _ in range(BATCH):
            before = observer.heard
            self._executor.spin_once(timeout_sec=0.0)
            if observer.heard == before:
                return
