"""Helpers shared by several test files: scenario variants and edits, a hand-made
Trace, bags written from the centralized simulation and read back independently, and
the comparison of a trial's samples with the centralized simulation."""

import contextlib
import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.time import Time as RosTime
from rclpy.serialization import serialize_message

from formation_common import names
from formation_common.names import TRIAL_START, robot_namespace
from formation_common.qos import LATCHED_QOS
from formation_common.codecs import (
    INTERNAL_FIELDS, broadcast_msg, internals_record_msg, neighbour_broadcasts_msg, odometry,
    reference_to_msg)
from formation_common.values import SharedTerms
from formation_controller.law import RobotState
from formation_controller.runtime import ControllerRuntime, RuntimeConfig
from formation_lab.scenario import ScenarioError, load_scenario, parse_scenario
from formation_lab.simulation import make_controllers, make_memories, simulate
from formation_lab.trace import Trace
from formation_tools.bag import PROVENANCE_TOPIC, SCENARIO_TOPIC, BagWriter, QosSettings
from formation_lab.samples import read_samples_csv, write_samples_csv
from formation_trials.params import node_params
from formation_trials.trial_figures import links

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / 'src' / 'formation_lab' / 'config' / 'scenarios'


# --- scenario variants ----------------------------------------------------------------

def scenario_data(name):
    """``scenarios/<name>.yaml`` as plain data."""
    return yaml.safe_load((ROOT / 'scenarios' / f'{name}.yaml').read_text())


def scenario_file(directory, name, **changes):
    """Write ``scenarios/<name>.yaml`` with the keys ``changes`` replaced into
    ``directory`` and return its path."""
    data = scenario_data(name)
    data.update(changes)
    path = Path(directory) / f'{name}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def short_scenario(tmp_path, duration_s=1.0, **changes):
    """swap4 for ``duration_s`` at a 20 ms control period, written into ``tmp_path``."""
    return scenario_file(tmp_path, 'swap4', duration_s=duration_s, control_period_s=0.02,
                         **changes)


# --- edits of a scenario's plain data and the refusals they must meet -----------------

def robot(data, robot_id):
    """The entry of ``robot_id`` in ``data['robots']``."""
    return next(entry for entry in data['robots'] if entry['id'] == robot_id)


def refused(data, *fragments):
    """Parse ``data``, expect a ScenarioError whose message holds every fragment."""
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message
    return message


def _parent(data, path):
    """The container that holds ``path[-1]``; a ``('robot', id)`` step picks a robot by id."""
    node = data
    for key in path[:-1]:
        node = robot(data, key[1]) if isinstance(key, tuple) else node[key]
    return node


def set_at(path, value):
    """An edit that sets the entry at ``path`` to ``value``."""
    def edit(data):
        _parent(data, path)[path[-1]] = value
    return edit


def delete_at(path):
    """An edit that removes the entry at ``path``."""
    def edit(data):
        del _parent(data, path)[path[-1]]
    return edit


#: The ``path`` step of robot 2.
R2 = ('robot', 2)


def refusal(name, edit, *fragments):
    """A refusal: ``edit`` breaks swap4, and the message must hold every fragment."""
    return pytest.param(edit, fragments, id=name)


# --- a hand-made Trace ----------------------------------------------------------------

PERIODS = 11
DT = 0.1
HEADING_REF = 0.1
LYAPUNOV = [16.0, 12.0, 8.0, 10.0, 6.0, 6.5, 4.0, 3.0, 2.0, 1.0, 0.5]


def make_trace(**changes) -> Trace:
    """A synthetic trial of three robots (R = 0.5 m) over 11 periods of 0.1 s, with the
    fields ``changes`` replaced.

    Robots 1 and 2 sit on the x axis at +-d/2 with d = 0.5 + 0.25 |k - 4|, so their
    clearance d - 1 is -0.5 at k = 4, exactly 0 at k = 2 and 6, and the pair collides at
    k = 2..6 (5 periods). Robot 3 stays 10 m away. The position errors are chosen so the
    worst one drops below 0.1 m for good at k = 8, and phi_II rises twice, by 2.0 at most.
    """
    k = np.arange(PERIODS)
    t = k * DT
    d = 0.5 + 0.25 * np.abs(k - 4)
    x = np.stack([-d / 2, d / 2, np.zeros(PERIODS)], axis=1)
    y = np.stack([np.zeros(PERIODS), np.zeros(PERIODS), np.full(PERIODS, 10.0)], axis=1)
    error = np.stack([
        np.where(k <= 6, 0.2, 0.05),
        np.where(k == 7, 0.15, 0.01),
        np.full(PERIODS, 0.05),
    ], axis=1)
    # Headings go around more than once so the wrap matters: at the end robot 1 is
    # 2 pi + 0.3 ahead of the reference, robot 2 0.2 behind, robot 3 2 pi - 0.1 behind.
    yaw = HEADING_REF + np.outer(np.linspace(0.0, 1.0, PERIODS),
                                 [2 * np.pi + 0.3, -0.2, -2 * np.pi + 0.1])
    theta_true = np.tile([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], (3, 1))
    approach = np.linspace(0.0, 1.0, PERIODS)[:, None, None]
    fields = dict(
        robot_ids=(1, 2, 3),
        safety_radius=np.full(3, 0.5),
        t=t,
        x=x,
        y=y,
        yaw=yaw,
        v=np.tile([0.5, 0.6, 0.7], (PERIODS, 1)),
        w=np.tile([0.1, -0.1, 0.0], (PERIODS, 1)),
        x_ref=x + error,
        y_ref=y.copy(),
        heading_ref=np.full(PERIODS, HEADING_REF),
        phi_e=yaw - HEADING_REF,
        theta_hat=approach * theta_true[None],
        theta_true=theta_true,
        torque=np.stack([np.sin(t)[:, None] * [1.0, 2.0, 3.0],
                         np.cos(t)[:, None] * [1.0, 2.0, 3.0]], axis=2),
        lyapunov=np.array(LYAPUNOV),
        lyapunov_applies=True,
        torque_limit_hits=np.array([3, 0, 1]),
        sample_every=3,
        diverged=None,
    )
    fields.update(changes)
    return Trace(**fields)


def single_robot(trace: Trace) -> Trace:
    """The first robot of ``trace`` alone."""
    one = {name: getattr(trace, name) for name in Trace.__dataclass_fields__}
    for name in ('x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref', 'phi_e', 'theta_hat', 'torque'):
        one[name] = one[name][:, :1]
    for name in ('safety_radius', 'theta_true', 'torque_limit_hits'):
        one[name] = one[name][:1]
    one['robot_ids'] = trace.robot_ids[:1]
    return Trace(**one)


# --- bags -----------------------------------------------------------------------------

EXCHANGE = QosSettings('reliable', 'transient_local', 100)
START_NS = 1_700_000_000_000_000_000


def read_ros2_messages(path):
    """``(topic, decoded message)`` of an MCAP file, by mcap's own ROS 2 decoder."""
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            yield channel.topic, decoded


def write_bag_of_simulation(path, scenario_path, skip=(), mode='lockstep', lost=None):
    """A bag as the recorder writes it, of the centralized simulation of ``scenario_path``:
    reference, odometry and internals (phi_e, Theta_hat and torques from the trace, the
    rest zero), one period every 20 ms of receive time. ``skip``: topics left out.
    ``lost``, a set of ``(period, sender, receiver)``: the bag also holds the relay's
    ``radio/neighbour_broadcasts``, every broadcast in range delivered but these."""
    scenario = load_scenario(scenario_path)
    trace = simulate(scenario)
    radii = [spec.comm_radius for spec in scenario.robots]
    writer = BagWriter(path)
    writer.write_text(SCENARIO_TOPIC, START_NS, scenario_path.read_text())
    writer.write_text(PROVENANCE_TOPIC, START_NS, json.dumps({'mode': mode}))
    topics = [('/reference', names.REFERENCE.type)]
    for spec in scenario.robots:
        ns = robot_namespace(spec.id)
        topics += [(f'{ns}/odom', 'nav_msgs/msg/Odometry'),
                   (f'{ns}/internals', names.INTERNALS.type)]
        if lost is not None:
            topics.append((f'{ns}/radio/neighbour_broadcasts', names.NEIGHBOUR_BROADCASTS.type))
    for topic, kind in topics:
        if topic not in skip:
            writer.add_topic(topic, kind, [EXCHANGE])
    for k, t in enumerate(trace.t):
        now = START_NS + k * 20_000_000
        if '/reference' not in skip:
            writer.write('/reference', now, serialize_message(
                reference_to_msg(scenario.reference.sample(t))))
        for c, spec in enumerate(scenario.robots):
            ns = robot_namespace(spec.id)
            if f'{ns}/odom' not in skip:
                writer.write(f'{ns}/odom', now, serialize_message(odometry(
                    t, ns, trace.x[k, c], trace.y[k, c], trace.yaw[k, c], trace.v[k, c],
                    trace.w[k, c])))
            record = dict.fromkeys(INTERNAL_FIELDS, 0.0)
            record.update(t=t, phi_e=trace.phi_e[k, c], tau_right=trace.torque[k, c, 0],
                          tau_left=trace.torque[k, c, 1],
                          **{f'theta_hat_{m}': trace.theta_hat[k, c, m] for m in range(6)})
            if f'{ns}/internals' not in skip:
                writer.write(f'{ns}/internals', now, serialize_message(internals_record_msg(record)))
            if lost is not None:
                senders = [scenario.robots[j].id for j, i in links(trace, radii, k) if i == c]
                casts = [broadcast_msg(t, RobotState(0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0),
                                       SharedTerms(j, (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0,
                                                   (0.0, 0.0)))
                         for j in senders if (k, j, spec.id) not in lost]
                writer.write(f'{ns}/radio/neighbour_broadcasts', now, serialize_message(
                    neighbour_broadcasts_msg(casts)))
    writer.close()
    return trace


# --- realtime trials in the suite ---------------------------------------------------------

#: The rate bound (``--rate-bound``) of the realtime trials whose point is not the
#: machine (a dead controller, a lost link, a pause, the law's safety live). Beside
#: the other xdist worker's multi-process trials, a realtime swap4 ran its controllers
#: at 20-25 Hz of 50 for seconds (2026-12-24, the suite's first minutes), which the
#: default bound (80 %) rightly ends as starved (exit 4): these tests judge the law at
#: what the suite leaves it, and the default bound itself is tested in
#: tests/test_fail_safe_live.py.
SUITE_RATE_BOUND = ('--rate-bound', '0.3')

#: The environment of a process a test kills outright (SIGKILL), and of its peers where
#: the runner starts them: Fast DDS's UDP transport only. Killed, a process can leave a
#: shared-memory port locked or corrupt (eProsima/Fast-DDS#5469): in one suite run
#: (2026-12-24) the relay then hung in ``publish`` to the killed recorder of
#: test_recording's fixture and stalled that trial, and the next processes printed
#: ``RTPS_TRANSPORT_SHM Error: Failed init_port`` to their output.
UDP_ONLY = {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}


# --- trials against the centralized simulation ----------------------------------------

def largest_difference(out, central, tmp_path):
    """Largest position difference [m] between the samples of the trial in ``out`` and
    the Trace ``central``, over every robot and sample (the sample counts must agree)."""
    central_dir = tmp_path / 'central'
    central_dir.mkdir()
    write_samples_csv(central, central_dir / 'samples.csv')
    trial = read_samples_csv(out / 'samples.csv')
    reference = read_samples_csv(central_dir / 'samples.csv')
    assert sorted(trial) == sorted(reference)
    worst = 0.0
    for rid in reference:
        assert len(trial[rid]['t']) == len(reference[rid]['t'])
        worst = max(worst, np.max(np.hypot(trial[rid]['x'] - reference[rid]['x'],
                                           trial[rid]['y'] - reference[rid]['y'])))
    return worst


# --- waiting on a live graph ------------------------------------------------------------

def wait_for_line(stream_path, text, timeout, writer=None):
    """Whether ``text`` appears in the file ``stream_path`` within ``timeout`` [s];
    once the process ``writer`` that writes it has exited, no longer waited for."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if stream_path.exists() and text in stream_path.read_text():
            return True
        if writer is not None and writer.poll() is not None:
            return stream_path.exists() and text in stream_path.read_text()
        time.sleep(0.2)
    return False


def spin_until(executor, condition, timeout):
    """Spin ``executor`` until ``condition()`` holds; False if it did not within ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def wait_for_subscribers(node, executor, topics, timeout=20.0, count=1):
    """Spin until every one of ``topics`` has at least ``count`` subscribers."""
    return spin_until(executor, lambda: all(node.count_subscribers(t) >= count for t in topics),
                      timeout)


#: What the tests hear /diagnostics with: volatile, as every node publishes it, and deep
#: enough to hold a whole short trial's statuses (12 nodes, each once a second and at
#: every refusal) while a test waits for the runner without spinning.
DIAGNOSTICS_LISTEN_QOS = QoSProfile(depth=2000)


def latest_status(arrays, name):
    """The newest DiagnosticStatus of the node ``name`` among DiagnosticArrays."""
    statuses = [status for array in arrays for status in array.status if status.name == name]
    return statuses[-1] if statuses else None


def refusals(arrays, name):
    """``{'rejected <topic>': count}`` of the newest status of the node ``name``."""
    status = latest_status(arrays, name)
    return {} if status is None else {kv.key: int(kv.value) for kv in status.values
                                      if kv.key.startswith('rejected ')}


def publish_trial_start(node, every_s=0.2):
    """Publish, as the reference generator does, a realtime trial's start instant: the
    node's ROS time now, on ``/trial/start_time`` every ``every_s`` (the subscriptions
    are volatile). Returns the instant [ns]."""
    start_ns = node.get_clock().now().nanoseconds
    publisher = node.create_publisher(Time, TRIAL_START.name, LATCHED_QOS)
    message = RosTime(nanoseconds=start_ns).to_msg()
    publisher.publish(message)
    node.create_timer(every_s, lambda: publisher.publish(message))
    return start_ns


# --- controller runtimes fed by hand (tests/test_runtime.py, test_controller_node.py) --

#: The control period of the runtimes :func:`runtimes` makes [s].
PERIOD = 0.01


def runtimes(scenario, mode='lockstep', at_robot=False, **timeouts):
    """Robot 1's and robot 2's runtimes of ``scenario``."""
    gains = scenario.controller.L_diag
    out = []
    for spec, law, memory in list(zip(scenario.robots, make_controllers(scenario),
                                      make_memories(scenario)))[:2]:
        out.append(ControllerRuntime(law, memory, RuntimeConfig(
            mode, PERIOD, at_robot, (gains, spec.physical.r, spec.physical.b), **timeouts)))
    return out


def start_state(spec):
    x, y, phi = spec.initial_pose
    return RobotState(x, y, phi, 0.0, 0.0)


def state_after_configure(node_class, **values):
    """The lifecycle state a ``node_class`` made with the parameter overrides
    ``values`` is in after it was told to configure, in a context of its own."""
    context = Context()
    rclpy.init(context=context)
    node = node_class(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in values.items()])
    try:
        node.trigger_configure()
        return node.lifecycle_state
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


@contextlib.contextmanager
def harnessed_node(node_class, scenario, fqn, mode='lockstep', plants='sim', **values):
    """The node ``fqn`` of ``scenario``'s params (lockstep unless ``mode``; ``values``
    override them), made from ``node_class`` in a context of its own, configured and
    active, every publish recorded as ``(topic, msg)`` in ``node.sent`` instead of sent
    (tests/test_controller_node.py, tests/test_sim_node.py, tests/test_robot_side_node.py)."""
    context = Context()
    namespace = fqn.rpartition('/')[0]
    rclpy.init(context=context, args=['--ros-args', '-r', f'__ns:={namespace}'])
    params = {**node_params(scenario, mode=mode, plants=plants)[fqn], **values}
    overrides = [Parameter(name, value=value) for name, value in params.items()
                 if name != 'use_sim_time']
    node = node_class(context=context, parameter_overrides=overrides)
    try:
        node.trigger_configure()
        node.trigger_activate()
        assert node.lifecycle_state == 'active'
        node.sent = []
        for publisher in node.publishers:
            publisher.publish = (lambda msg, topic=publisher.topic_name:
                                 node.sent.append((topic, msg)))
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
