"""Robots on hosts of their own, made on this machine: Linux network namespaces.

``./scripts/run --hosts namespaces`` puts each robot's nodes (its dynamics node or
robot side, its controller) in a network namespace of its own, a host with its own
address, and the shared nodes (reference generator, relay, clock, collision monitor,
recorder, markers and the runner itself) in another. The shared host holds a bridge,
``br0`` at :data:`SHARED_ADDRESS`; each robot host is linked to it by a veth pair
(``r<id>`` on the bridge, ``eth0`` in the robot's host, at ``10.77.0.(10 + id)``), so
every message between a robot and the rest crosses a real network stack. Fast DDS
runs over UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: ``/dev/shm`` is shared
between namespaces, and shared memory would bypass the links) and discovers either
by multicast on the bridge or through the Fast DDS discovery server
(``fast-discovery-server``, from the wheels) on the shared host, with
``ROS_DISCOVERY_SERVER`` (the runner and the recorder, which look at the whole
graph, as super clients).

The kernel here has no netem: delay and loss stay the relay's to model. A link can be
taken down and up again (:meth:`NamespaceNetwork.set_link`), as a robot's radio
that drops out. Making namespaces needs root (``CAP_SYS_ADMIN``, ``CAP_NET_ADMIN``);
:func:`namespaces_refusal` says why where they cannot be made.

The namespaces are named ``ft<tag>-shared`` and ``ft<tag>-robot_<id>`` (the tag is
the trial's ROS domain, unique among the trials of a machine) and are deleted when
the trial ends; the runner's process, which entered the shared one, keeps it until
it exits. The module imports neither rclpy nor message types: it runs ``ip``.
"""

import ctypes
import glob
import os
import shutil
import subprocess
import time
from dataclasses import dataclass, field

from formation_common.names import RUNNER_NODE

#: The shared host's address on the bridge (the discovery server listens there).
SHARED_ADDRESS = '10.77.0.1'
#: The prefix length of the hosts' network.
PREFIX = 24
#: The discovery server's port (Fast DDS's default).
DISCOVERY_PORT = 11811
#: How the hosts discover each other (``--discovery``).
DISCOVERY = ('multicast', 'server')
#: What the discovery server prints once it serves, and how long it may take [s].
SERVER_RUNNING = 'Server is running'
SERVER_START_S = 10.0
_CLONE_NEWNET = 0x40000000


class HostsError(RuntimeError):
    """The namespaces could not be made (the message says which command failed)."""


@dataclass
class Host:
    """One host: its ``name`` (``shared`` or ``robot_<id>``), network namespace,
    address and the processes (labels) it runs."""
    name: str
    netns: str
    address: str
    nodes: list = field(default_factory=list)

    def record(self):
        """What ``provenance.json`` lists of it (``hosts``)."""
        return {'name': self.name, 'namespace': self.netns, 'address': self.address,
                'nodes': list(self.nodes)}


def namespaces_refusal():
    """Why namespaces cannot be made here (None if they can)."""
    if os.geteuid() != 0:
        return 'network namespaces need root (CAP_SYS_ADMIN and CAP_NET_ADMIN)'
    if shutil.which('ip') is None:
        return "network namespaces need the 'ip' command (iproute2)"
    return None


def hosts_refusal(hosts, processes, remote_robots):
    """Why a trial of this layout cannot run on hosts of their own (None if it can,
    or without ``hosts``)."""
    if hosts is None:
        return None
    if processes != 'per-node' or remote_robots:
        return ('hosts of their own need one process per node and every robot started here '
                '(no --processes, no --remote-robots)')
    return namespaces_refusal()


def robot_address(rid):
    """The address of robot ``rid``'s host."""
    return f'10.77.0.{10 + rid}'


def plan_hosts(tag, robot_ids):
    """``{name: Host}``: the shared host and one per robot of ``robot_ids``."""
    hosts = {'shared': Host('shared', f'ft{tag}-shared', SHARED_ADDRESS)}
    for rid in robot_ids:
        if not 0 <= rid <= 240:
            raise HostsError(f'robot id {rid}: a host address needs an id of 0 to 240')
        hosts[f'robot_{rid}'] = Host(f'robot_{rid}', f'ft{tag}-robot_{rid}', robot_address(rid))
    return hosts


def host_of(proc_namespace, hosts):
    """The host of a process in ROS namespace ``proc_namespace`` (``/robot_<id>``: that
    robot's, if it has one; anything else: the shared host)."""
    return hosts.get(proc_namespace.strip('/'), hosts['shared'])


def discovery_environment(discovery, super_client=False):
    """The environment of a process on a host: UDP only, discovery across the
    hosts' network (by multicast, or through the server)."""
    env = {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    if discovery == 'server':
        env['ROS_DISCOVERY_SERVER'] = f'{SHARED_ADDRESS}:{DISCOVERY_PORT}'
        if super_client:
            env['ROS_SUPER_CLIENT'] = 'TRUE'
    return env


def discovery_server_command(prefix):
    """The command line of the discovery server on the shared host, from the
    environment ``prefix`` (``sys.prefix``: the venv)."""
    return [os.path.join(prefix, 'bin', 'fast-discovery-server'), '-i', '0', '-l',
            SHARED_ADDRESS, '-p', str(DISCOVERY_PORT)]


def discovery_server_libraries(prefix):
    """What the server binary of the wheels needs on ``LD_LIBRARY_PATH``: the venv's
    ``lib`` (Fast DDS) and the wheel's own bundled libraries."""
    return [os.path.join(prefix, 'lib'),
            *glob.glob(os.path.join(prefix, 'lib', 'python*', 'site-packages',
                                    'ros_fastrtps.libs'))]


def _ip(*args):
    done = subprocess.run(['ip', *args], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise HostsError(f'ip {" ".join(args)}: {done.stderr.strip()}')


class NamespaceNetwork:
    """The namespaces of ``hosts`` (:func:`plan_hosts`), linked by a bridge on the
    shared host: :meth:`up`, :meth:`enter`, :meth:`set_link`, :meth:`down`."""

    def __init__(self, hosts):
        self.hosts = hosts
        self.shared = hosts['shared']
        self._made = []

    def up(self):
        """Make every namespace, the bridge and the links, and route multicast on them.

        Raises
        ------
        HostsError
            If a command fails (what was made is deleted again).
        """
        try:
            for host in self.hosts.values():
                # Left by a runner killed outright: the trial's domain, which names
                # them, is this trial's alone now (formation_trials.domains).
                subprocess.run(['ip', 'netns', 'del', host.netns], capture_output=True,
                               check=False)
                _ip('netns', 'add', host.netns)
                self._made.append(host.netns)
                _ip('-n', host.netns, 'link', 'set', 'lo', 'up')
            shared = self.shared.netns
            _ip('-n', shared, 'link', 'add', 'br0', 'type', 'bridge')
            _ip('-n', shared, 'addr', 'add', f'{SHARED_ADDRESS}/{PREFIX}', 'dev', 'br0')
            _ip('-n', shared, 'link', 'set', 'br0', 'up')
            _ip('-n', shared, 'route', 'add', '224.0.0.0/4', 'dev', 'br0')
            for name, host in self.hosts.items():
                if host is self.shared:
                    continue
                link = self.link_name(name)
                _ip('-n', shared, 'link', 'add', link, 'type', 'veth', 'peer', 'name', 'eth0',
                    'netns', host.netns)
                _ip('-n', shared, 'link', 'set', link, 'master', 'br0')
                _ip('-n', shared, 'link', 'set', link, 'up')
                _ip('-n', host.netns, 'addr', 'add', f'{host.address}/{PREFIX}', 'dev', 'eth0')
                _ip('-n', host.netns, 'link', 'set', 'eth0', 'up')
                _ip('-n', host.netns, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
        except HostsError:
            self.down()
            raise

    @staticmethod
    def link_name(host_name):
        """The bridge's end of a robot host's link (``robot_3`` -> ``r3``)."""
        return 'r' + host_name.rpartition('_')[2]

    def enter(self, host):
        """Move this process (its network, for the sockets it opens from now on) into
        ``host``'s namespace."""
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        fd = os.open(f'/var/run/netns/{host.netns}', os.O_RDONLY)
        try:
            if libc.setns(fd, _CLONE_NEWNET) != 0:
                raise HostsError(f'setns {host.netns}: {os.strerror(ctypes.get_errno())}')
        finally:
            os.close(fd)

    def set_link(self, host_name, up):
        """Take robot host ``host_name``'s link to the bridge down (``up`` False) or up."""
        _ip('-n', self.shared.netns, 'link', 'set', self.link_name(host_name),
            'up' if up else 'down')

    def prefix(self, host):
        """What a command is run under to run on ``host``."""
        return ['ip', 'netns', 'exec', host.netns]

    def down(self):
        """Delete the namespaces made (a process still in one keeps it until it exits)."""
        for netns in reversed(self._made):
            subprocess.run(['ip', 'netns', 'del', netns], capture_output=True, check=False)
        self._made = []


class TrialHosts:
    """The hosts of one trial: which process runs where, their environment, the
    network and the discovery server, for :class:`formation_trials.trial.TrialRunner`.

    ``procs`` are the trial's :class:`formation_trials.processes.NodeProcess` (one
    robot's nodes each, or the shared ones); ``discovery`` one of :data:`DISCOVERY`.
    """

    def __init__(self, discovery, procs, robot_ids, prefix):
        if discovery not in DISCOVERY:
            raise ValueError(f'discovery must be one of {DISCOVERY}, got {discovery!r}')
        self.discovery = discovery
        self._procs = procs
        self._robot_ids = list(robot_ids)
        self._prefix = prefix
        self.hosts = {}
        self.network = None
        self._server = None

    def environment(self, super_client=True):
        """The discovery environment of the runner (a super client) or of a node."""
        return discovery_environment(self.discovery, super_client)

    def start(self, tag, log_dir):
        """Make the hosts (namespaces named by ``tag``), place each process on its
        host, start the discovery server (``discovery`` server) and move this process
        onto the shared host.

        Raises
        ------
        HostsError
            If the namespaces or the server cannot be made.
        """
        self.hosts = plan_hosts(tag, self._robot_ids)
        self.network = NamespaceNetwork(self.hosts)
        self.network.up()
        try:
            self._place_and_serve(log_dir)
        except (HostsError, OSError):
            self.stop()
            raise
        self.network.enter(self.hosts['shared'])

    def _place_and_serve(self, log_dir):
        """Each process on its host, with its environment; the discovery server."""
        for proc in self._procs:
            host = host_of(proc.namespace, self.hosts)
            host.nodes.append(proc.label)
            proc.prefix = self.network.prefix(host)
            proc.env_extra = self.environment(super_client=proc.whole_graph)
        if self.discovery == 'server':
            log = open(log_dir / 'discovery_server.log', 'w')
            env = dict(os.environ)
            env['LD_LIBRARY_PATH'] = os.pathsep.join(
                [*discovery_server_libraries(self._prefix), env.get('LD_LIBRARY_PATH', '')])
            self._server = subprocess.Popen(
                [*self.network.prefix(self.hosts['shared']),
                 *discovery_server_command(self._prefix)],
                env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
            log.close()
            self._wait_for_server(log_dir / 'discovery_server.log')
            self.hosts['shared'].nodes.insert(0, 'fast-discovery-server')
        self.hosts['shared'].nodes.append('/' + RUNNER_NODE)

    def _wait_for_server(self, log_path, timeout=SERVER_START_S):
        """Until the server says it runs (nodes started before would find it only at
        their next announcement)."""
        deadline = time.monotonic() + timeout
        while SERVER_RUNNING not in log_path.read_text(errors='replace'):
            if self._server.poll() is not None or time.monotonic() > deadline:
                raise HostsError(f'the discovery server did not start: {log_path}')
            time.sleep(0.05)

    def records(self):
        """``provenance.json``'s ``hosts``."""
        return [host.record() for host in self.hosts.values()]

    def stop(self):
        """End the discovery server and delete the namespaces."""
        if self._server is not None and self._server.poll() is None:
            self._server.terminate()
            try:
                self._server.wait(5.0)
            except subprocess.TimeoutExpired:
                self._server.kill()
                self._server.wait()
        if self.network is not None:
            self.network.down()
