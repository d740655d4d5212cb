"""The processes of a trial: which there are, how each starts, and how they are stopped.

A trial's nodes run in child processes started as ``ros2 run`` starts them (one node
each, or many in a ``trial_container``), each with its log file, dying with the
runner (``PR_SET_PDEATHSIG``). This module lays them out (:func:`trial_nodes`),
orders their activation (:func:`activation_groups`), says how to start them by hand
(:func:`by_hand`, the runner's ``--print-commands``), starts them, has them print their Python stacks (SIGUSR1, handled by
:func:`formation_common.executor.init_with_stop_flag`), and stops them: SIGINT, a
grace period, then SIGKILL. It knows nothing of ROS beyond the command line, so the
layout can be tested without starting anything; the trial itself is
:mod:`formation_trials.trial`.
"""

import ctypes
import os
import shlex
import signal
import subprocess
import time
from pathlib import Path

from ament_index_python.packages import get_package_prefix

from formation_common.names import COLLISION_MONITOR_NODE, RUNNER_NODE, RobotNames
from formation_trials.container import container_arguments, hosted_nodes
from formation_trials.manager_plan import activation_groups as plan_activation_groups

_PR_SET_PDEATHSIG = 1


def _die_with_parent():
    # Runs in the child before exec: if the runner dies, even by SIGKILL, the
    # kernel sends the child SIGTERM, so no node outlives its trial.
    ctypes.CDLL('libc.so.6', use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


class NodeProcess:
    """One process of the trial, started as ``ros2 run`` would start it.

    ``hosted`` lists the ``(executable, fully qualified name)`` of the lifecycle
    nodes it runs (default: the one node ``namespace/name`` of ``executable``);
    ``label`` names the process in logs and messages; ``stop_s`` is how much longer
    than a node it may take to stop on purpose (the recorder drains what is in flight).
    """

    def __init__(self, package, executable, name, namespace='', arguments=(), hosted=None,
                 stop_s=0.0):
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
        self.stop_s = stop_s
        #: What the command runs under (``ip netns exec NS``: another host) and what
        #: its environment adds (:mod:`formation_trials.hosts`).
        self.prefix = []
        self.env_extra = {}
        #: Whether it looks at the whole graph (a discovery server's super client).
        self.whole_graph = False

    def ros_arguments(self, params_file, enclave_prefix=None):
        """What follows the executable: its own arguments, then ``--ros-args`` with the
        namespace, the params file and (SROS2) the enclave."""
        arguments = [*self.arguments, '--ros-args']
        if self.namespace:
            arguments += ['-r', f'__ns:={self.namespace}']
        arguments += ['--params-file', str(params_file)]
        if enclave_prefix:
            # One enclave per process: a container's nodes share its participant.
            arguments += ['--enclave', enclave_path(enclave_prefix, '/' + self.label.strip('/'))]
        return arguments

    def command(self, params_file, enclave_prefix=None):
        """The command line, as ``ros2 run`` would give it (``--enclave`` for SROS2)."""
        return [os.path.join(get_package_prefix(self.package), 'lib', self.package,
                             self.executable), *self.ros_arguments(params_file, enclave_prefix)]

    def ros2_run_line(self, params_file, enclave_prefix=None):
        """The ``ros2 run`` line that starts this process as :meth:`command` does."""
        return shlex.join(['ros2', 'run', self.package, self.executable,
                           *self.ros_arguments(params_file, enclave_prefix)])

    def start(self, params_file, env, log_dir, enclave_prefix=None):
        command = self.command(params_file, enclave_prefix)
        self.log_path = log_dir / (self.label.strip('/').replace('/', '.') + '.log')
        with open(self.log_path, 'w') as log:
            self.popen = subprocess.Popen([*self.prefix, *command], env={**env, **self.env_extra},
                                          stdout=log, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)


class ToolProcess(NodeProcess):
    """The bag recorder or the marker publisher: a lifecycle node like the others,
    with a params file of its own."""

    def __init__(self, executable, params_file, stop_s=0.0):
        super().__init__('formation_trials', executable, executable, stop_s=stop_s)
        self.params_file = params_file
        self.whole_graph = True

    def ros_arguments(self, params_file, enclave_prefix=None):
        """As :meth:`NodeProcess.ros_arguments`, with the tool's own params file."""
        return super().ros_arguments(Path(self.params_file).resolve(), enclave_prefix)


def enclaves(prefix, procs):
    """The SROS2 enclaves under ``prefix`` of the runner and of every process of
    ``procs``, for ``ros2 security create_enclave``."""
    return [enclave_path(prefix, name) for name in [RUNNER_NODE, *(proc.label for proc in procs)]]


def enclave_path(prefix, name):
    """The SROS2 enclave of the process ``name`` (a node's fully qualified name, or a
    container's) under ``prefix`` (e.g. ``/formation``)."""
    return '/' + '/'.join(part for part in (prefix + '/' + name).split('/') if part)


def container_process(name, robot_ids, trial_nodes=(), robots=RobotNames()):
    """A ``trial_container`` process running those robots' nodes (in the namespaces of
    ``robots``) and trial-wide nodes."""
    return NodeProcess('formation_trials', 'trial_container', name,
                       arguments=container_arguments(robot_ids, trial_nodes, robots),
                       hosted=hosted_nodes(robot_ids, trial_nodes, robots))


def trial_nodes(scenario, mode, processes='per-node', remote_robots=(), monitor=False,
                plants='sim'):
    """The processes of a trial, in start order.

    ``processes``: ``'per-node'`` (every node its own process), ``'one'`` (every node
    in one ``trial_container``) or an integer K (robots K at a time in a
    ``trial_container``; the reference generator, relay and clock their own). The
    robots of ``remote_robots`` get no process: theirs run elsewhere. ``monitor``: the
    collision monitor too, always in a process of its own, so that nothing the
    other nodes do to their process (a callback that hangs, a crash) takes it along.
    ``plants`` ``'external'``: each robot's ``robot_side`` node instead of its
    dynamics node (one process per node).

    Raises
    ------
    ValueError
        For any other ``processes``, or external plants not one process per node.
    """
    if processes not in ('per-node', 'one') and not (isinstance(processes, int) and processes >= 1):
        raise ValueError(f"processes must be 'per-node', 'one' or an int >= 1, got {processes!r}")
    if plants == 'external' and processes != 'per-node':
        raise ValueError('external plants run with one process per node')
    ids = [spec.id for spec in scenario.robots if spec.id not in remote_robots]
    robots = scenario.robot_names
    safety = [NodeProcess('formation_safety', 'collision_monitor',
                          COLLISION_MONITOR_NODE)] if monitor else []
    if processes == 'one':
        trial_wide = ['reference_generator', 'range_relay']
        if mode == 'lockstep':
            trial_wide.append('lockstep_clock')
        return [container_process('trial_container', ids, trial_wide, robots), *safety]
    nodes = [NodeProcess('reference_generator', 'reference_generator', 'reference_generator'),
             NodeProcess('formation_network', 'range_relay', 'range_relay')]
    if processes == 'per-node':
        motors = (NodeProcess('formation_robot', 'robot_side', 'robot_side', ns)
                  if plants == 'external' else
                  NodeProcess('robot_sim_node', 'robot_sim', 'robot_sim', ns)
                  for ns in map(robots.namespace, ids))
        for rid, motor in zip(ids, motors):
            ns = robots.namespace(rid)
            nodes += [motor,
                      NodeProcess('formation_controller', 'formation_controller',
                                  'formation_controller', ns)]
    else:
        for start in range(0, len(ids), processes):
            group = ids[start:start + processes]
            nodes.append(container_process(f'trial_container_{group[0]}-{group[-1]}', group,
                                           robots=robots))
    if mode == 'lockstep':
        nodes.append(NodeProcess('formation_network', 'lockstep_clock', 'lockstep_clock'))
    return nodes + safety


def activation_groups(hosted):
    """``hosted``, tuples ending ``(executable, fully qualified name)``, in the groups
    to activate one after the other (:func:`formation_trials.manager_plan.
    activation_groups`: everything that reacts to time, then what starts it)."""
    by_fqn = {entry[-1]: entry for entry in hosted}
    return [[by_fqn[fqn] for fqn in group]
            for group in plan_activation_groups([entry[-1] for entry in hosted])]


def by_hand(procs, params_file, enclave_prefix=None, remote_robots=(), network=False,
            domain_id=None, robots=RobotNames()):
    """The shell lines that start the processes ``procs`` of a trial by hand, as the
    runner starts them (``--print-commands``): the discovery settings of the trial's
    environment, one ``ros2 run`` line per process (each in a terminal of its own),
    then the ``ros2 lifecycle set`` lines in the runner's order: configure every node
    (those of ``remote_robots`` too, in the namespaces of ``robots``), then activate
    them by :func:`activation_groups`."""
    lines = ['# the environment of every terminal below']
    if domain_id is not None:
        lines.append(f'export ROS_DOMAIN_ID={domain_id}')
    lines.append('unset ROS_AUTOMATIC_DISCOVERY_RANGE' if network
                 else 'export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST')
    lines.append('# one process per terminal')
    lines += [proc.ros2_run_line(params_file, enclave_prefix) for proc in procs]
    hosted = ([entry for proc in procs for entry in proc.hosted]
              + hosted_nodes(remote_robots, robots=robots))
    lines.append('# once every node is up: configure all, then activate them, the reference '
                 'generator and the clock last')
    lines += [f'ros2 lifecycle set {fqn} configure' for _, fqn in hosted]
    lines += [f'ros2 lifecycle set {fqn} activate'
              for group in activation_groups(hosted) for _, fqn in group]
    return lines


def tail(path, lines=15):
    """The last ``lines`` lines of the log at ``path`` ('' if it cannot be read)."""
    try:
        return ''.join(Path(path).read_text(errors='replace').splitlines(True)[-lines:])
    except OSError:
        return ''


def dump_stacks(procs, why, say):
    """Have ``procs`` print their threads' Python stacks to their logs (SIGUSR1,
    :func:`formation_common.executor.init_with_stop_flag`), and ``say`` where."""
    procs = [proc for proc in procs if proc.popen is not None and proc.popen.poll() is None]
    for proc in procs:
        proc.popen.send_signal(signal.SIGUSR1)
    if procs:
        # The stack is printed by the signal handler itself; a moment for the write.
        time.sleep(0.5)
        for proc in procs:
            say(f'{proc.label} ({why}): its Python stack is at the end of {proc.log_path}')


def stop_processes(procs, say):
    """Stop every started process of ``procs``: SIGINT, then SIGKILL after a grace
    period (a process that needs it first prints its stack, :func:`dump_stacks`).

    Returns whether a process that was alive ended with a non-zero code not reported
    before (each is said).
    """
    # Destroying a node takes up to ~0.2 s on a loaded machine (each of its
    # endpoints unmatches from the others of its process): a process of 67
    # nodes needed over 10 s.
    timeout = 10.0 + 0.3 * max(len(proc.hosted) for proc in procs)
    started = [proc for proc in procs if proc.popen is not None]
    alive = {proc for proc in started if proc.popen.poll() is None}
    for proc in alive:
        proc.popen.send_signal(signal.SIGINT)
        # A frozen (stopped) process takes its SIGINT once continued.
        proc.popen.send_signal(signal.SIGCONT)
    sent = time.monotonic()
    failed = False
    for proc in started:
        try:
            proc.popen.wait(max(0.0, sent + timeout + proc.stop_s - time.monotonic()))
        except subprocess.TimeoutExpired:
            dump_stacks([proc], f'not stopped {timeout + proc.stop_s:g} s after SIGINT, killed',
                        say)
            proc.popen.kill()
            proc.popen.wait()
        if proc in alive and proc.popen.returncode != 0 and not proc.reported:
            say(f'process {proc.label} ended with code {proc.popen.returncode} '
                f'(log: {proc.log_path})')
            failed = True
    return failed
