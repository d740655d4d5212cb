"""``trial SCENARIO --out DIR [--realtime]``: one distributed trial, end to end.

Starts every node of the trial as its own process, the way ``ros2 run`` starts it
(the reference generator, the range relay, each robot's dynamics node and controller,
and in lockstep the clock owner), with the parameters generated from the scenario;
or, with ``--processes``, several robots' nodes (or all nodes) per process in
``trial_container`` processes (:mod:`formation_trials.container`).
It configures them, waits until every topic has the publishers and subscribers it
needs, activates them (the reference generator and the clock last, so the trial's
time starts only when everything is active), records what the nodes publish, prints
a progress line, stops every process, and writes the same outputs as the centralized
simulation, computed from what the nodes published.

A process that dies is reported at once, with its name and exit code. In lockstep
the trial ends there (time cannot advance without it); in realtime it goes on to
its end, so that what the others did about it is recorded, and the outputs are
written either way. A lockstep period that does not complete is caught by the clock
owner's watchdog (``--stall-timeout-s``), which names the silent node; the runner
ends the trial on its report.

Exit status: 0 for a clean trial; 1 for a collision or divergence; 2 for a scenario
that cannot be run; 3 when a node could not start or be configured, a process died,
or the lockstep exchange stalled; 130 when interrupted.
"""

import argparse
import ctypes
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from ament_index_python.packages import get_package_prefix
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from formation_trials.container import container_arguments, hosted_nodes, robot_id_list
from formation_controller.conversions import internals_from_msg
from formation_common import names
from formation_common.names import robot_namespace
from formation_trials.params import write_params_file
from formation_trials.periods import PeriodLog, build_trace, divergence
from formation_trials.markers import write_markers_params
from formation_trials.recorder import write_recorder_params
from formation_controller.scenario import ScenarioError, load_scenario
from formation_trials.outputs import write_trial_outputs
from formation_controller.simulation import progress_figures
from formation_common.records import RecordError
from reference_generator.conversions import reference_from_msg
from formation_common.executor import init_with_stop_flag, make_executor
from formation_common.lifecycle import quiet_subscription
from formation_common.qos import EXCHANGE_QOS
from robot_sim_node.conversions import planar_state

EXIT_OK, EXIT_UNSAFE, EXIT_SCENARIO, EXIT_FAILURE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: Measured on this project's Fast DDS: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST a
#: lockstep trial of 36 participants started, one of 37 stalled at t = 0 (some
#: participants never matched), and the same 37 started with --network.
LOCALHOST_PARTICIPANTS = 36
_PR_SET_PDEATHSIG = 1


class TrialFailure(Exception):
    """The trial could not run to its end; the message says which node and why."""


def _die_with_parent():
    # Runs in the child before exec: if the runner dies, even by SIGKILL, the
    # kernel sends the child SIGTERM, so no node outlives its trial.
    ctypes.CDLL('libc.so.6', use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


class TransitionFailed(Exception):
    """A lifecycle node that offered no service or refused a transition."""

    def __init__(self, fqn, reason):
        super().__init__(f'{fqn}: {reason}')
        self.fqn = fqn
        self.reason = reason


#: The primary state each transition the runner asks for starts from and ends in.
TRANSITION_STATES = {
    Transition.TRANSITION_CONFIGURE: (State.PRIMARY_STATE_UNCONFIGURED,
                                      State.PRIMARY_STATE_INACTIVE),
    Transition.TRANSITION_ACTIVATE: (State.PRIMARY_STATE_INACTIVE, State.PRIMARY_STATE_ACTIVE),
    Transition.TRANSITION_DEACTIVATE: (State.PRIMARY_STATE_ACTIVE, State.PRIMARY_STATE_INACTIVE),
}

#: Seconds without an answer before the runner asks a node for its state.
ANSWER_WAIT_S = 5.0


def change_states(node, executor, fqns, transition, timeout=30.0, waiting=None):
    """Ask the lifecycle nodes ``fqns`` for ``transition``, all at once; wait for all.

    ``waiting`` is called while services are awaited (the runner checks its
    processes there). An answer can be lost: the service may reply before it has
    matched this client's response reader (seen under load, once in a CI run). A
    node that has not answered within :data:`ANSWER_WAIT_S` is asked for its state
    (its single-threaded executor answers after any transition it is running): in
    the target state it has done it; still in the start state, it never got the
    request, which is sent again. A node that has moved on refuses the transition
    a second time, so the request is never repeated blindly.

    Raises
    ------
    TransitionFailed
        Naming the first node that offers no ``change_state`` service within
        ``timeout`` or does not succeed.
    """
    clients = {fqn: node.create_client(ChangeState, f'{fqn}/change_state') for fqn in fqns}
    state_clients = {fqn: node.create_client(GetState, f'{fqn}/get_state') for fqn in fqns}
    deadline = time.monotonic() + timeout
    start_state, goal_state = TRANSITION_STATES[transition]

    def ask(fqn):
        request = ChangeState.Request()
        request.transition.id = transition
        return clients[fqn].call_async(request)

    def wait(future, seconds):
        rclpy.spin_until_future_complete(
            node, future, executor=executor,
            timeout_sec=max(0.1, min(seconds, deadline - time.monotonic())))
        return future.done()

    try:
        for fqn in fqns:
            for client in (clients[fqn], state_clients[fqn]):
                while not client.wait_for_service(timeout_sec=0.2):
                    if waiting is not None:
                        waiting()
                    if time.monotonic() > deadline:
                        raise TransitionFailed(fqn, 'no lifecycle service')
        futures = {fqn: ask(fqn) for fqn in fqns}
        for fqn in fqns:
            while not wait(futures[fqn], ANSWER_WAIT_S):
                if time.monotonic() >= deadline:
                    raise TransitionFailed(fqn, 'no answer')
                state = state_clients[fqn].call_async(GetState.Request())
                if not wait(state, ANSWER_WAIT_S):
                    continue
                current = state.result().current_state.id
                if current == goal_state:
                    break
                if current == start_state:
                    clients[fqn].remove_pending_request(futures[fqn])
                    futures[fqn] = ask(fqn)
            else:
                if not futures[fqn].result().success:
                    raise TransitionFailed(fqn, 'refused')
    finally:
        for client in (*clients.values(), *state_clients.values()):
            node.destroy_client(client)


class NodeProcess:
    """One process of the trial, started as ``ros2 run`` would start it.

    ``hosted`` lists the ``(executable, fully qualified name)`` of the lifecycle
    nodes it runs (default: the one node ``namespace/name`` of ``executable``);
    ``label`` names the process in logs and messages.
    """

    def __init__(self, package, executable, name, namespace='', arguments=(), hosted=None):
        self.package = package
        self.executable = executable
        self.fqn = f'{namespace}/{name}'
        self.label = self.fqn if hosted is None else name
        self.namespace = namespace
        self.arguments = list(arguments)
        self.hosted = hosted or [(executable, self.fqn)]
        self.popen = None
        self.log_path = None
        self.reported = False

    def command(self, params_file, enclave_prefix=None):
        """The command line, as ``ros2 run`` would give it (``--enclave`` for SROS2)."""
        command = [os.path.join(get_package_prefix(self.package), 'lib', self.package,
                                self.executable), *self.arguments,
                   '--ros-args', '--params-file', str(params_file)]
        if self.namespace:
            command += ['-r', f'__ns:={self.namespace}']
        if enclave_prefix:
            # One enclave per process: a container's nodes share its participant.
            command += ['--enclave', enclave_path(enclave_prefix, '/' + self.label.strip('/'))]
        return command

    def start(self, params_file, env, log_dir, enclave_prefix=None):
        command = self.command(params_file, enclave_prefix)
        self.log_path = log_dir / (self.label.strip('/').replace('/', '.') + '.log')
        with open(self.log_path, 'w') as log:
            self.popen = subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)


def enclave_path(prefix, name):
    """The SROS2 enclave of the process ``name`` (a node's fully qualified name, or a
    container's) under ``prefix`` (e.g. ``/formation``)."""
    return '/' + '/'.join(part for part in (prefix + '/' + name).split('/') if part)


def container_process(name, robot_ids, trial_nodes=()):
    """A ``trial_container`` process running those robots' nodes and trial-wide nodes."""
    return NodeProcess('formation_trials', 'trial_container', name,
                       arguments=container_arguments(robot_ids, trial_nodes),
                       hosted=hosted_nodes(robot_ids, trial_nodes))


def trial_nodes(scenario, mode, processes='per-node', remote_robots=()):
    """The processes of a trial, in start order.

    ``processes``: ``'per-node'`` (every node its own process), ``'one'`` (every node
    in one ``trial_container``) or an integer K (robots K at a time in a
    ``trial_container``; the reference generator, relay and clock their own). The
    robots of ``remote_robots`` get no process: theirs run elsewhere.

    Raises
    ------
    ValueError
        For any other ``processes``.
    """
    if processes not in ('per-node', 'one') and not (isinstance(processes, int) and processes >= 1):
        raise ValueError(f"processes must be 'per-node', 'one' or an int >= 1, got {processes!r}")
    ids = [spec.id for spec in scenario.robots if spec.id not in remote_robots]
    if processes == 'one':
        trial_wide = ['reference_generator', 'range_relay']
        if mode == 'lockstep':
            trial_wide.append('lockstep_clock')
        return [container_process('trial_container', ids, trial_wide)]
    nodes = [NodeProcess('reference_generator', 'reference_generator', 'reference_generator'),
             NodeProcess('robot_sim_node', 'range_relay', 'range_relay')]
    if processes == 'per-node':
        for rid in ids:
            ns = robot_namespace(rid)
            nodes += [NodeProcess('robot_sim_node', 'robot_sim', 'robot_sim', ns),
                      NodeProcess('formation_controller', 'formation_controller',
                                  'formation_controller', ns)]
    else:
        for start in range(0, len(ids), processes):
            group = ids[start:start + processes]
            nodes.append(container_process(f'trial_container_{group[0]}-{group[-1]}', group))
    if mode == 'lockstep':
        nodes.append(NodeProcess('robot_sim_node', 'lockstep_clock', 'lockstep_clock'))
    return nodes


def expected_endpoints(scenario, mode, recorded=False):
    """``(topic, publishers, subscribers)`` every trial needs before it may start;
    ``recorded``: the recorder subscribes to each of them too."""
    lockstep = mode == 'lockstep'
    out = [(names.REFERENCE.name, 1, len(scenario.robots) + 1)]
    if lockstep:
        out.append((names.CLOCK.name, 1, len(scenario.robots) + 1))
    for spec in scenario.robots:
        command = names.CMD_VEL if spec.output == 'velocity' else names.CMD_WHEEL_TORQUE
        out += [(names.robot_topic(spec.id, topic), 1, subscribers) for topic, subscribers in (
            (names.ODOM, 3 + lockstep), (command, 1), (names.BROADCAST, 1),
            (names.NEIGHBOUR_STATES, 1), (names.NEIGHBOUR_BROADCASTS, 1), (names.INTERNALS, 1))]
    return [(topic, pubs, subs + recorded) for topic, pubs, subs in out]


class ToolProcess(NodeProcess):
    """The bag recorder or the marker publisher: a lifecycle node like the others,
    with a params file of its own."""

    def __init__(self, executable, params_file):
        super().__init__('formation_trials', executable, executable)
        self.params_file = params_file

    def start(self, params_file, env, log_dir, enclave_prefix=None):
        super().start(self.params_file, env, log_dir, enclave_prefix)


class Recorder(PeriodLog):
    """What the runner hears of the trial, kept per control period."""

    def __init__(self, node, scenario, say):
        super().__init__(scenario)
        self._say = say
        for rid in self.ids:
            quiet_subscription(node, Odometry, names.robot_topic(rid, names.ODOM),
                               lambda msg, rid=rid: self._on_odom(rid, msg), EXCHANGE_QOS)
            quiet_subscription(node, Float64MultiArray, names.robot_topic(rid, names.INTERNALS),
                               lambda msg, rid=rid: self._on_internals(rid, msg), EXCHANGE_QOS)
        quiet_subscription(node, Float64MultiArray, names.REFERENCE.name, self._on_reference,
                           EXCHANGE_QOS)

    def _on_odom(self, rid, msg):
        t, *state = planar_state(msg)
        self.add_odom(rid, t, tuple(state))

    def _on_internals(self, rid, msg):
        try:
            record = internals_from_msg(msg)
        except RecordError as err:
            # Not recorded: the period then stays incomplete, and the stall report
            # names this topic.
            self._say(f'{names.robot_topic(rid, names.INTERNALS)} refused: {err}')
            return
        self.add_internals(rid, record)

    def _on_reference(self, msg):
        try:
            ref = reference_from_msg(msg)
        except RecordError as err:
            self._say(f'/reference refused: {err}')
            return
        self.add_reference(ref)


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
        How the nodes are spread over processes (:func:`trial_nodes`).
    remote_robots : sequence of int
        Robots whose nodes run in processes started elsewhere (another machine,
        ``trial_container`` with the same params file): the runner waits for them,
        drives their lifecycles and records them, but neither starts nor stops them.
    enclave_prefix : str, optional
        SROS2: start every process with ``--enclave <prefix>/<its name>`` and the
        runner with ``<prefix>/trial_runner``.
    record : bool
        Record every topic of the trial to the bag ``out_dir/bag``.
    markers : bool
        Publish ``/trial/markers`` (MarkerArray) for RViz or Foxglove.
    """

    def __init__(self, scenario_path, out_dir, mode='lockstep', relay=None, domain_id=None,
                 network=False, stall_timeout_s=10.0, progress=True, processes='per-node',
                 remote_robots=(), enclave_prefix=None, record=True, markers=False):
        self.scenario_path = Path(scenario_path)
        self.scenario = load_scenario(self.scenario_path)
        self.out_dir = Path(out_dir)
        self.mode = mode
        self.relay = dict(relay or {})
        env_domain = os.environ.get('ROS_DOMAIN_ID')
        self.domain_id = domain_id if domain_id is not None else (
            int(env_domain) if env_domain else random.Random().randrange(1, 101))
        self.network = network
        self.stall_timeout_s = stall_timeout_s
        self.progress = progress
        self.processes = processes
        unknown = sorted(set(remote_robots) - {spec.id for spec in self.scenario.robots})
        if unknown:
            raise ScenarioError(f'remote robots {unknown} are not in the scenario')
        self.remote_robots = sorted(remote_robots)
        self.enclave_prefix = enclave_prefix
        self.nodes = trial_nodes(self.scenario, mode, processes, self.remote_robots)
        self.record = record
        if record:
            self.nodes.insert(0, ToolProcess('trial_recorder', self.out_dir / 'recorder.yaml'))
        self.markers = markers
        if markers:
            self.nodes.insert(0, ToolProcess('trial_markers', self.out_dir / 'markers.yaml'))
        self.died = []
        self._clock_report = None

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
        return env

    def run(self, command_line=None):
        """Run the trial to its end; return the exit status."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        log_dir = self.out_dir / 'logs'
        log_dir.mkdir(exist_ok=True)
        params_file = self.out_dir / 'params.yaml'
        write_params_file(self.scenario, params_file, self.mode, self.relay,
                          self.stall_timeout_s if self.mode == 'lockstep' else None)
        env = self._environment()
        if self.record:
            # Like the other outputs, the bag of an earlier run into DIR is replaced.
            shutil.rmtree(self.out_dir / 'bag', ignore_errors=True)
            write_recorder_params(
                self.out_dir / 'recorder.yaml', self.out_dir / 'bag', self.scenario, self.mode,
                self.scenario_path.resolve(), params_file.resolve(),
                ' '.join(command_line or ['trial']),
                {'ros_domain_id': self.domain_id,
                 'relay': {'delay_s': 0.0, 'loss_probability': 0.0, 'seed': 0, **self.relay}})
        if self.markers:
            write_markers_params(self.out_dir / 'markers.yaml', self.scenario_path.resolve())
        # The runner's own participant reads its discovery settings from the environment.
        for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY'):
            if key in env:
                os.environ[key] = env[key]
            else:
                os.environ.pop(key, None)
        self._say(f'{self.scenario.name}: {len(self.scenario.robots)} robots, {self.mode}, '
                  f'ROS_DOMAIN_ID={self.domain_id}, {len(self.nodes)} processes, logs in {log_dir}'
                  + (f'; robots {self.remote_robots} run elsewhere' if self.remote_robots else ''))
        if not self.network and len(self.nodes) + 1 > LOCALHOST_PARTICIPANTS:
            self._say(f'WARNING: {len(self.nodes) + 1} DDS participants with localhost-only '
                      f'discovery; beyond {LOCALHOST_PARTICIPANTS} some never match here (the '
                      'trial then stalls at t = 0): use --processes K (fewer processes) or '
                      '--network')
        init_args = None
        if self.enclave_prefix:
            init_args = ['trial', '--ros-args', '--enclave',
                         enclave_path(self.enclave_prefix, 'trial_runner')]
        # SIGINT and SIGTERM only raise a flag, turned into KeyboardInterrupt where the
        # runner checks its processes.
        self._signalled = init_with_stop_flag(init_args)
        node = Node('trial_runner')
        self._executor = make_executor()
        self._executor.add_node(node)
        status = EXIT_FAILURE
        diverged = None
        self._rows = 0
        start_wall = time.monotonic()
        try:
            for proc in self.nodes:
                proc.start(params_file, env, log_dir, self.enclave_prefix)
            recorder = Recorder(node, self.scenario, self._say)
            quiet_subscription(node, DiagnosticArray, names.DIAGNOSTICS.name, self._on_diagnostics,
                               EXCHANGE_QOS)
            hosted = [(proc, exe, fqn) for proc in self.nodes for exe, fqn in proc.hosted]
            hosted += [(None, exe, fqn) for exe, fqn in hosted_nodes(self.remote_robots)]
            self._transition_all(node, Transition.TRANSITION_CONFIGURE, 'configure', hosted)
            self._wait_for_discovery(node)
            # Everything that reacts to time first, then what starts it: the
            # reference generator, then (lockstep) the clock, whose t = 0 tick the
            # others must not miss.
            starters = ('reference_generator', 'lockstep_clock')
            groups = [[h for h in hosted if h[1] not in starters]]
            groups += [[h for h in hosted if h[1] == name] for name in starters]
            for group in groups:
                if group:
                    self._transition_all(node, Transition.TRANSITION_ACTIVATE, 'activate', group)
            start_wall = time.monotonic()
            diverged = self._monitor(node, recorder)
            status = EXIT_UNSAFE if diverged else EXIT_OK
            if self.died:
                self._say(f'the trial ran to its end without {", ".join(self.died)}')
                status = EXIT_FAILURE
        except TrialFailure as err:
            self._say(f'FAILED: {err}')
            status = EXIT_FAILURE
        except KeyboardInterrupt:
            self._say('interrupted')
            status = EXIT_INTERRUPTED
        finally:
            wall = time.monotonic() - start_wall
            status = self._stop_all(status)
            self._executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
        # Whatever ended the trial, what was recorded up to there is written.
        rows = self._rows
        if rows > 0:
            trace = build_trace(recorder, rows, diverged)
            metrics = write_trial_outputs(
                trace, self.scenario_path, self.out_dir,
                command_line=command_line or ['trial'], mode=self.mode,
                extra={'wall_time_s': wall, 'ros_domain_id': self.domain_id,
                       'relay': {'delay_s': 0.0, 'loss_probability': 0.0, 'seed': 0, **self.relay},
                       'processes': len(self.nodes), 'process_layout': self.processes,
                       'remote_robots': self.remote_robots, 'died': self.died},
                extra_metrics={'timing': recorder.timing(wall)})
            self._say(f'{trace.t[-1]:.1f} s of trial in {wall:.1f} s wall; min clearance '
                      f'{_fmt(metrics["min_clearance_m"], "m")}, final position error '
                      f'{_fmt(metrics["final_position_error_m"], "m")}, convergence time '
                      f'{_fmt(metrics["convergence_time_s"], "s")}')
            self._say(f'metrics, samples and plots in {self.out_dir}')
            if self.record:
                self._say(f'every topic recorded in {self.out_dir / "bag"} '
                          f'(./scripts/analyze, ./scripts/replay)')
            if metrics['collisions'] and status == EXIT_OK:
                self._say(f'{metrics["collisions"]} COLLISION samples')
                status = EXIT_UNSAFE
        return status

    def _transition_all(self, node, transition, label, hosted, timeout=30.0):
        """``hosted``: the ``(process, executable, fully qualified name)`` to change."""
        try:
            change_states(node, self._executor, [fqn for _, _, fqn in hosted], transition, timeout,
                          waiting=self._check_processes)
        except TransitionFailed as err:
            proc = next(p for p, _, fqn in hosted if fqn == err.fqn)
            if proc is None:
                raise TrialFailure(f'{err.fqn} (started elsewhere) could not {label}: '
                                   f'{err.reason}') from None
            raise TrialFailure(f'{err.fqn} could not {label}: {err.reason} (log: {proc.log_path}):\n'
                               + _tail(proc.log_path)) from None

    def _wait_for_discovery(self, node, timeout=30.0):
        deadline = time.monotonic() + timeout
        needed = expected_endpoints(self.scenario, self.mode, self.record)
        while True:
            short = [(topic, pubs, subs) for topic, pubs, subs in needed
                     if node.count_publishers(topic) < pubs or node.count_subscribers(topic) < subs]
            if not short:
                break
            self._check_processes()
            if time.monotonic() > deadline:
                lines = ', '.join(f'{t} ({node.count_publishers(t)}/{p} pub, '
                                  f'{node.count_subscribers(t)}/{s} sub)' for t, p, s in short)
                raise TrialFailure(f'discovery incomplete after {timeout:g} s: {lines}')
            self._executor.spin_once(timeout_sec=0.1)
        # The runner sees the graph; give the other participants a moment to match
        # the same endpoints before the first reliable message goes out.
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            self._executor.spin_once(timeout_sec=0.1)

    def _check_processes(self, running=False):
        """Report a process that died; raise unless the trial is ``running`` in realtime.

        Raises
        ------
        KeyboardInterrupt
            Once the runner was told to stop (SIGINT, SIGTERM).
        """
        if self._signalled:
            raise KeyboardInterrupt
        for proc in self.nodes:
            code = proc.popen.poll()
            if code is None or proc.reported:
                continue
            text = (f'process {proc.label} exited with code {code} (log: {proc.log_path}):\n'
                    + _tail(proc.log_path))
            if not (running and self.mode == 'realtime'):
                raise TrialFailure(text)
            proc.reported = True
            self.died.append(proc.label)
            self._say(f'{text}the realtime trial goes on without it')

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name == '/' + names.CLOCK_NODE and status.level == DiagnosticStatus.ERROR:
                self._clock_report = status.message

    def _monitor(self, node, recorder):
        sc = self.scenario
        n_rows = sc.n_periods + 1
        every = max(1, round(10.0 / sc.control_period_s))
        limits = sc.divergence
        printed = -1
        last_progress = time.monotonic()
        start = time.monotonic()
        next_sample = start
        while self._rows < n_rows:
            rows = self._rows
            self._executor.spin_once(timeout_sec=0.02)
            self._check_processes(running=True)
            if self.mode == 'lockstep':
                while rows < n_rows and recorder.complete(rows):
                    rows += 1
                    last_progress = time.monotonic()
                self._rows = rows
                if self._clock_report is not None:
                    silent = _silent_part(self._clock_report)
                    self._dump_stacks(
                        [proc for proc in self.nodes if _names_a_node_of(silent, proc)],
                        'silent in the stall')
                    raise TrialFailure(self._clock_report)
                if time.monotonic() - last_progress > self.stall_timeout_s + 20.0:
                    raise TrialFailure(f'lockstep stalled at t = {rows * sc.control_period_s:.3f} s: '
                                       f'nothing from {", ".join(recorder.missing(rows))} for '
                                       f'{self.stall_timeout_s + 20.0:g} s, and no word from '
                                       f'/{names.CLOCK_NODE}')
            else:
                now = time.monotonic()
                while now >= next_sample and rows < n_rows:
                    if recorder.sample_latest(rows):
                        rows += 1
                    next_sample += sc.control_period_s
            shown = (rows - 1) // every * every
            if self.progress and rows and shown > printed:
                printed = shown
                self._progress(recorder, shown, time.monotonic() - start)
            self._rows = rows
            diverged = divergence(recorder, rows - 1, limits) if rows else None
            if diverged:
                self._say(f'DIVERGED: robot {diverged["robot"]} at t = {diverged["t_s"]:.3f} s: '
                          f'{diverged["reason"]}')
                return diverged
        return None

    def _progress(self, recorder, k, wall):
        ref = recorder.reference[k]
        specs = self.scenario.robots
        states = [recorder.odom[k][s.id] for s in specs]
        clearance, error = progress_figures(
            [st[0] for st in states], [st[1] for st in states],
            [ref.x + s.offset[0] for s in specs], [ref.y + s.offset[1] for s in specs],
            [s.safety_radius for s in specs])
        t = k * self.scenario.control_period_s
        self._say(f't = {t:7.1f} s   min clearance {clearance:7.3f} m   max tracking error '
                  f'{error:7.3f} m   ({t / max(wall, 1e-9):.2f} trial s per wall s)')

    def _stop_all(self, status, timeout=None):
        if timeout is None:
            # Destroying a node takes up to ~0.2 s on a loaded machine (each of its
            # endpoints unmatches from the others of its process): a process of 67
            # nodes needed over 10 s.
            timeout = 10.0 + 0.3 * max(len(proc.hosted) for proc in self.nodes)
        started = [proc for proc in self.nodes if proc.popen is not None]
        alive = {proc for proc in started if proc.popen.poll() is None}
        for proc in alive:
            proc.popen.send_signal(signal.SIGINT)
            # A frozen (stopped) process takes its SIGINT once continued.
            proc.popen.send_signal(signal.SIGCONT)
        deadline = time.monotonic() + timeout
        for proc in started:
            try:
                proc.popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self._dump_stacks([proc], f'not stopped {timeout:g} s after SIGINT, killed')
                proc.popen.kill()
                proc.popen.wait()
            if proc in alive and proc.popen.returncode != 0 and not proc.reported:
                self._say(f'process {proc.label} ended with code {proc.popen.returncode} '
                          f'(log: {proc.log_path})')
                status = status or EXIT_FAILURE
        return status

    def _dump_stacks(self, procs, why):
        """Have ``procs`` print their threads' Python stacks to their logs (SIGUSR1,
        :func:`formation_common.executor.init_with_stop_flag`), and say where."""
        procs = [proc for proc in procs if proc.popen is not None and proc.popen.poll() is None]
        for proc in procs:
            proc.popen.send_signal(signal.SIGUSR1)
        if procs:
            # The stack is printed by the signal handler itself; a moment for the write.
            time.sleep(0.5)
            for proc in procs:
                self._say(f'{proc.label} ({why}): its Python stack is at the end of '
                          f'{proc.log_path}')


def _silent_part(report):
    """The nodes a clock owner's stall report names as silent (all of it, if none)."""
    found = re.search(r'silent \(published nothing when asked\): ([^;]*)', report)
    return found.group(1) if found else report


def _names_a_node_of(text, proc):
    """Whether ``text`` names one of the nodes ``proc`` hosts (whole names only)."""
    return any(re.search(re.escape(fqn) + r'(?![\w/])', text) for _, fqn in proc.hosted)


def _fmt(value, unit):
    return 'none' if value is None else f'{value:.3f} {unit}'


def _tail(path, lines=15):
    try:
        return ''.join(Path(path).read_text(errors='replace').splitlines(True)[-lines:])
    except OSError:
        return ''


def _process_layout(text):
    if text in ('per-node', 'one'):
        return text
    try:
        robots = int(text)
    except ValueError:
        robots = 0
    if robots < 1:
        raise argparse.ArgumentTypeError(f"expected per-node, one or a number of robots >= 1, got {text!r}")
    return robots


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='trial', description='Run one distributed formation trial.')
    parser.add_argument('scenario', type=Path)
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('--realtime', action='store_true',
                        help='wall-clock timers instead of lockstep sim time')
    parser.add_argument('--delay-s', type=float, default=0.0, help='radio delay of every link [s]')
    parser.add_argument('--loss', type=float, default=0.0, help='radio loss probability per link')
    parser.add_argument('--seed', type=int, default=0, help='seed of the radio loss draws')
    parser.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID (default: drawn per trial)')
    parser.add_argument('--network', action='store_true',
                        help='discover across machines (default: this machine only)')
    parser.add_argument('--stall-timeout-s', type=float, default=10.0,
                        help='lockstep: wall seconds without a complete period before the '
                             'trial ends, naming the silent node (default 10)')
    parser.add_argument('--enclave-prefix',
                        help='SROS2: start each node with --enclave PREFIX/<namespace>/<node>')
    parser.add_argument('--print-enclaves', action='store_true',
                        help='print the enclave of every node of the trial (with '
                             '--enclave-prefix) and exit, for `ros2 security create_enclave`')
    parser.add_argument('--processes', type=_process_layout, default='per-node',
                        help="per-node (default: every node its own process), one (every node "
                             "in one process) or K (K robots' nodes per process)")
    parser.add_argument('--remote-robots', type=robot_id_list, default=[], metavar='IDS',
                        help='comma-separated robots whose nodes run elsewhere (another machine): '
                             'waited for, driven and recorded, never started or stopped')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')
    parser.add_argument('--no-bag', action='store_true',
                        help='do not record the trial to DIR/bag')
    parser.add_argument('--markers', action='store_true',
                        help='publish /trial/markers (MarkerArray) for RViz or Foxglove')
    args = parser.parse_args(argv)
    try:
        runner = TrialRunner(args.scenario, args.out, 'realtime' if args.realtime else 'lockstep',
                             relay={'delay_s': args.delay_s, 'loss_probability': args.loss,
                                    'seed': args.seed},
                             domain_id=args.domain_id, network=args.network,
                             stall_timeout_s=args.stall_timeout_s, progress=not args.quiet,
                             processes=args.processes, remote_robots=args.remote_robots,
                             enclave_prefix=args.enclave_prefix, record=not args.no_bag,
                             markers=args.markers)
    except ScenarioError as err:
        print(f'trial: {err}', file=sys.stderr)
        return EXIT_SCENARIO
    if args.print_enclaves:
        prefix = args.enclave_prefix or '/formation'
        for name in ['trial_runner', *(proc.label for proc in runner.nodes)]:
            print(enclave_path(prefix, name))
        return EXIT_OK
    return runner.run(command_line=['trial', *(argv if argv is not None else sys.argv[1:])])


if __name__ == '__main__':
    sys.exit(main())
