"""``trial_recorder``: records topics to a rosbag2 bag (MCAP storage) from their
serialized messages.

Started by the trial runner as one more lifecycle node (its parameters in
``recorder.yaml``), or on its own against any running system::

    trial_recorder BAG_DIR --all                          every topic that appears
    trial_recorder BAG_DIR --topics /robot_1/odom /clock  these (types from the graph)

Each message is written as it arrived (CDR bytes, stamped with its wall-clock
receive time, as ``ros2 bag record`` does), under the type definition installed
on this machine and the QoS its publishers offer. Every ``flush_period_s`` the
pending chunk goes to disk, so a recorder killed outright loses at most that much
(``recover`` completes such a bag). The scenario file and the trial's
provenance are stored as the first messages of ``/trial/scenario`` and
``/trial/provenance`` (``std_msgs/String``, YAML and JSON), so the bag alone is
enough to analyse the trial. A trial's ``/tf`` is recorded as its plants publish
it; standalone, against a graph without one, every recorded ``nav_msgs/Odometry``
also gives one ``/tf`` message (``map -> robot_<id>/base_link``,
:mod:`formation_tools.tf_bag`), so RViz and Foxglove place the robots on replay; not
when the graph has a ``/tf`` of its own to record, nor with ``tf_from_odometry:
false`` (``--no-tf``).
"""

import argparse
import os
import json
import sys
import time
from functools import partial
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from formation_tools.bag import (PROVENANCE_TOPIC, SCENARIO_TOPIC, BagError, BagWriter,
                                      QosSettings)
from formation_tools.qos_matching import (UnknownType, endpoint_qos, matching_subscription_qos,
                                        message_class, qos_settings)
from formation_trials.outputs import provenance_record
from formation_tools.tf_bag import OdometryTf
from formation_common import names
from formation_trials.params import dump_params
from formation_common.executor import run_node, start_at_once
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import Param, ParameterError, declare
from formation_common.bounded_yaml import YamlError, load_yaml_text
from formation_common.qos import (
    DIAGNOSTICS_QOS, EXCHANGE_QOS, SENSOR_QOS, TF_STATIC_QOS, tf_qos)

#: How often the recorder looks at the graph for topics it still has to subscribe to [s].
DISCOVERY_PERIOD_S = 0.5
#: When told to stop, the recorder takes what is still in flight from publishers that
#: are gone until nothing of theirs has arrived for QUIET_S (on a loaded machine that
#: backlog takes seconds), for DRAIN_LIMIT_S at most; a topic that still has a
#: publisher then (a stranger on a recorded topic) does not hold the bag open.
QUIET_S = 0.2
DRAIN_LIMIT_S = 6.0
#: How long a trial's recorder waits for the trial's publishers to go when told to stop.
TRIAL_LINGER_S = 3.0
#: How much longer than a node a trial's recorder may take to stop: its linger, then
#: its drain (a runner that stopped it sooner under load lost the bag's end).
STOP_S = TRIAL_LINGER_S + DRAIN_LIMIT_S
#: The ``custom_data`` key of ``metadata.yaml`` that lists the topics still publishing
#: when the bag was closed (comma-separated; absent when none were).
STILL_PUBLISHING_KEY = 'still_publishing_at_close'


#: What a trial publishes for each robot, in the order the bag lists it.
ROBOT_TOPICS = (names.ODOM, names.JOINT_STATES, names.CMD_WHEEL_TORQUE, names.BROADCAST,
                names.NEIGHBOUR_STATES, names.NEIGHBOUR_BROADCASTS, names.INTERNALS)
#: ... and with the torque loop at the robot, where the wheel torques give way to the
#: loop's command and the loop's internals.
ROBOT_TOPICS_LOOP_AT_ROBOT = (names.ODOM, names.JOINT_STATES, names.LOOP_COMMAND,
                              names.LOOP_INTERNALS, names.BROADCAST, names.NEIGHBOUR_STATES,
                              names.NEIGHBOUR_BROADCASTS, names.INTERNALS)


def trial_topics(scenario, mode, monitor=False, plants='sim'):
    """``[(topic, type)]`` of everything a trial publishes, in a stable order: the
    e-stop too (a person's, heeded by every dynamics node; it has no message unless one
    was sent), with the project's plants their ``/tf``, ``/tf_static`` and each
    robot's ``robot_description``, and with the
    collision monitor (``monitor``) every robot's stop. With
    external plants (``plants``), each robot's odometry is its robot side's
    ``formation/odom`` (the plant's, one per control period, as the formation used
    it: the plant's 200 Hz and the efforts, four times the messages, cost the
    recorder more than it could keep up with beside the trial; the torques are in
    ``robot_loop/internals``), and there are no joint states."""
    trial_wide = [names.REFERENCE, names.TRIAL_START, names.DIAGNOSTICS] + (
        [names.CLOCK] if mode == 'lockstep' else [])
    trial_wide.append(names.E_STOP)
    if plants != 'external':
        trial_wide += [names.TF, names.TF_STATIC]
    out = [(topic.name, topic.type) for topic in trial_wide]
    robot_topics = (ROBOT_TOPICS_LOOP_AT_ROBOT if scenario.torque_loop.at_robot
                    else ROBOT_TOPICS)
    if plants == 'external':
        robot_topics = tuple(names.FORMATION_ODOM if topic == names.ODOM else topic
                             for topic in robot_topics if topic != names.JOINT_STATES)
    else:
        # Each model once (latched), so a viewer of the bag draws the robots.
        robot_topics = (*robot_topics, names.ROBOT_DESCRIPTION)
    for spec in scenario.robots:
        out += [(scenario.robot_names.topic(spec.id, topic), topic.type) for topic in robot_topics]
        if spec.output == 'velocity':
            out.append((scenario.robot_names.topic(spec.id, names.CMD_VEL), names.CMD_VEL.type))
        if monitor:
            out.append((scenario.robot_names.topic(spec.id, names.SAFETY_STOP), names.SAFETY_STOP.type))
    return out


def write_recorder_params(path, bag_dir, scenario, mode, scenario_path, params_file,
                          command_line, provenance_extra, monitor=False, plants='sim'):
    """The recorder's params file: every topic of the trial (``monitor``: with the
    collision monitor's), the scenario and provenance; no /tf written from the
    odometry: the project's plants publish it live (recorded), an external plant's
    stack its own."""
    topics = trial_topics(scenario, mode, monitor, plants)
    Path(path).write_text(dump_params({'/' + names.RECORDER_NODE: {'ros__parameters': {
        'bag_path': str(bag_dir), 'topics': [t for t, _ in topics],
        'types': [kind for _, kind in topics],
        'tf_from_odometry': False,
        'linger_s': TRIAL_LINGER_S,
        'scenario_file': str(scenario_path), 'params_file': str(params_file),
        'command_line': command_line, 'trial_mode': mode,
        'provenance_extra': json.dumps(provenance_extra, sort_keys=True)}}}))


def report_bag(bag, say):
    """``say`` whether the trial's bag at ``bag`` was closed, and which topics still
    published then."""
    metadata = bag / 'metadata.yaml'
    if not metadata.exists():
        say(f'the bag in {bag} was not closed (its recorder was stopped): '
            f'./scripts/recover {bag} completes it')
        return
    try:
        info = load_yaml_text(metadata.read_text(), str(metadata)) or {}
    except YamlError as err:
        say(f'the bag in {bag} has a metadata.yaml that cannot be read: {err}')
        return
    custom = info.get('rosbag2_bagfile_information', {}).get('custom_data') or {}
    busy = custom.get(STILL_PUBLISHING_KEY)
    if busy:
        say(f'recorded in {bag}; still publishing when it closed (the rest of what '
            f'they sent is not in it): {busy.replace(",", ", ")}')
    else:
        say(f'every topic recorded in {bag} (./scripts/analyze, ./scripts/replay)')


class TrialRecorderNode(ProjectNode):
    """Lifecycle node writing what it hears to a bag; it records from *configure* on,
    so nothing the other nodes publish when they are activated is missed."""

    def __init__(self, name='trial_recorder', **kwargs):
        super().__init__(name, **kwargs)
        self._bag = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.written = 0

    def parameters(self):
        return [
            Param('bag_path', '', 'bag directory to create at configure; it must not exist '
                                  '(set a new one before configuring the next trial)',
                  read_only=False),
            Param('topics', [''], 'topics to record'),
            Param('types', [''], 'their types (package/msg/Type), in the order of topics; '
                                 'empty: taken from the graph when the topic appears'),
            Param('sensor_topics', [''], 'of topics, those subscribed best effort and volatile, '
                                         'which every publisher matches (a robot driver\'s '
                                         'odometry); the others with the exchange QoS'),
            Param('all_topics', False, 'record every topic that appears in the graph'),
            Param('flush_period_s', 1.0, 'wall seconds between chunks written to disk: at most '
                                         'what a recorder killed outright loses',
                  low=0.0, positive=True),
            Param('linger_s', 0.5, 'when told to stop: wall seconds to wait for the recorded '
                                   "topics' publishers to leave, so their last messages are in",
                  low=0.0),
            Param('scenario_file', '', 'scenario stored on /trial/scenario (empty: none)'),
            Param('params_file', '', 'params file of the trial, stored in the provenance'),
            Param('command_line', '', 'command that started the trial, for the provenance'),
            Param('trial_mode', '', 'lockstep or realtime, for the provenance'),
            Param('provenance_extra', '{}', 'JSON object merged into the provenance'),
            Param('tf_from_odometry', True, 'write /tf into the bag from every recorded '
                                            "odometry (its frame -> its child frame), unless "
                                            'the graph has a /tf to record'),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        self._recorded = {}
        self._pending = set()
        self._unrecordable = set()
        self._last_ns = {}
        # While stopping: the topics that still have a publisher, and the messages
        # taken from the others (what is left of the trial in flight).
        self._live = set()
        self._drained = 0
        self.written = 0
        # /tf from the odometry: the converter (None: not written) and its topics.
        self._tf = None
        self._tf_sources = set()
        topics = [t for t in p['topics'] if t]
        types = [t for t in p['types'] if t]
        if types and len(types) != len(topics):
            raise ParameterError(f'types names {len(types)} types for {len(topics)} topics')
        if not topics and not p['all_topics']:
            raise ParameterError('nothing to record: give topics or all_topics')
        if not p['bag_path']:
            raise ParameterError('bag_path is empty')
        try:
            extra = json.loads(p['provenance_extra'])
        except json.JSONDecodeError as err:
            raise ParameterError(f'provenance_extra is not JSON: {err}') from None
        if p['tf_from_odometry'] and names.TF.name not in topics:
            self._tf = OdometryTf()
        try:
            self._bag = BagWriter(p['bag_path'])
            self._store_trial(p, extra)
            # Topics given with their types are the trial's own, published with the
            # exchange QoS but for the sensor topics and the transforms; they are
            # subscribed at once, before any publisher exists.
            sensor = set(p['sensor_topics'])
            for topic, type_name in zip(topics, types):
                self._subscribe(topic, type_name, [qos_settings(
                    DIAGNOSTICS_QOS if topic == names.DIAGNOSTICS.name else
                    tf_qos(p['trial_mode']) if topic == names.TF.name else
                    TF_STATIC_QOS if topic == names.TF_STATIC.name else
                    SENSOR_QOS if topic in sensor else EXCHANGE_QOS)])
        except (BagError, UnknownType, OSError) as err:
            raise ParameterError(str(err)) from None
        self._pending = {t for t in topics if t not in self._recorded}
        self._all = p['all_topics']
        self._linger_s = p['linger_s']
        self._bag.flush()
        self.create_timer(p['flush_period_s'], self._bag.flush, clock=self._steady)
        if self._pending or self._all:
            self.create_timer(DISCOVERY_PERIOD_S, self._discover, clock=self._steady)
            self._discover()
        self.get_logger().info(f'recording to {p["bag_path"]}')

    def _store_trial(self, p, extra):
        now = time.time_ns()
        stored = [QosSettings('reliable', 'transient_local', 1)]
        if p['scenario_file']:
            text = Path(p['scenario_file']).read_text(encoding='utf-8')
            self._bag.write_text(SCENARIO_TOPIC, now, text, stored)
            self._bag.set_custom_data('scenario', text)
        params_text = (Path(p['params_file']).read_text(encoding='utf-8') if p['params_file']
                       else None)
        record = provenance_record(command_line=p['command_line'] or ['trial_recorder'],
                                   mode=p['trial_mode'] or 'unknown',
                                   extra={**extra, 'params_yaml': params_text})
        text = json.dumps(record, indent=2, sort_keys=True)
        self._bag.write_text(PROVENANCE_TOPIC, now, text, stored)
        self._bag.set_custom_data('provenance', text)

    def _subscribe(self, topic, type_name, offered):
        cls = message_class(type_name)
        self._bag.add_topic(topic, type_name, offered)
        if type_name == names.ODOM.type:
            self._tf_sources.add(topic)
        self._recorded[topic] = self.subscribe(
            cls, topic, lambda data, topic=topic: self._on_message(topic, data),
            matching_subscription_qos(offered), raw=True, inactive=True)

    def _on_message(self, topic, data):
        now = time.time_ns()
        self._bag.write(topic, now, data)
        self._last_ns[topic] = now
        self.written += 1
        if self._tf is not None and topic in self._tf_sources:
            self._write_tf(topic, now, data)
        if topic not in self._live:
            self._drained += 1

    def _write_tf(self, topic, now, data):
        try:
            tf = self._tf.tf_message(data)
        except ValueError as err:
            self.get_logger().warning(f'{topic}: no /tf from this message: {err}',
                                      throttle_duration_sec=5.0)
            return
        self._tf.add_topic(self._bag)
        self._bag.write(names.TF.name, now, tf)
        self.written += 1

    def _discover(self):
        if self._tf is not None and self.count_publishers(names.TF.name):
            # A live /tf is the truth; it is recorded like any topic (with --all).
            self._tf = None
            self.get_logger().info('the graph has a /tf: no /tf written from the odometry')
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._unrecordable or \
                    not (self._all or topic in self._pending):
                continue
            offered = endpoint_qos(self, topic)
            if not offered:
                continue
            try:
                self._subscribe(topic, types[0], offered)
            except (UnknownType, BagError) as err:
                self._unrecordable.add(topic)
                self.get_logger().warning(f'{topic} not recorded: {err}')
                continue
            self._pending.discard(topic)
            self.get_logger().info(f'recording {topic} ({types[0]})')

    def before_stop(self, executor):
        """Take what is still in flight before closing the bag: wait (up to ``linger_s``)
        until the recorded topics have no publisher left, then drain (a bounded drain:
        :data:`DRAIN_LIMIT_S`). Topics that still deliver then are logged and listed
        in ``metadata.yaml`` under :data:`STILL_PUBLISHING_KEY`."""
        if self._bag is None:
            return
        deadline = time.monotonic() + self._linger_s
        while time.monotonic() < deadline and any(
                self._others_publish(topic) for topic in self._recorded):
            executor.spin_once(timeout_sec=0.05)
        self._live = {topic for topic in self._recorded if self._others_publish(topic)}
        start = time.monotonic()
        quiet_until = start + QUIET_S
        while time.monotonic() < min(quiet_until, start + DRAIN_LIMIT_S):
            before = self._drained
            executor.spin_once(timeout_sec=0.05)
            if self._drained != before:
                quiet_until = time.monotonic() + QUIET_S
        recent = time.time_ns() - 2 * QUIET_S * 1e9
        # Every node says how it is once a second until its process ends: that
        # /diagnostics still comes is no message of the trial left in flight.
        busy = sorted(topic for topic, last in self._last_ns.items()
                      if topic in self._live and last > recent
                      and topic != names.DIAGNOSTICS.name)
        if busy:
            self.get_logger().warning(
                f'closing the bag while {len(busy)} topic(s) still publish: {", ".join(busy)}')
            self._bag.set_custom_data(STILL_PUBLISHING_KEY, ','.join(busy))

    def _others_publish(self, topic):
        """Whether a node other than this one publishes ``topic``: the recorder's own
        ``/diagnostics`` publisher lives until it ends (counted, it held every trial's
        bag open for the whole ``linger_s``)."""
        if not self.count_publishers(topic):
            return False   # the count is a tenth of the endpoints' details
        me = (self.get_name(), self.get_namespace())
        return any((info.node_name, info.node_namespace) != me
                   for info in self.get_publishers_info_by_topic(topic))

    def cleanup(self):
        self._close()

    def destroy_node(self):
        self._close()
        super().destroy_node()

    def _close(self):
        if self._bag is not None:
            self._bag.close()
            self._bag = None
            # Its own cost, for whoever weighs recording against the trial's load.
            self.get_logger().info(f'bag closed: {self.written} messages; recorder CPU '
                                   f'{time.process_time():.1f} s')


def main(args=None):
    """Entry point of ``ros2 run formation_trials trial_recorder``.

    Without arguments (beyond ``--ros-args``) it is a lifecycle node waiting to be
    configured; with a bag path it records at once.
    """
    argv = remove_ros_args(args if args is not None else sys.argv)[1:]
    if not argv:
        return run_node(TrialRecorderNode, args)
    parser = argparse.ArgumentParser(
        prog='trial_recorder', description='Record topics of a running ROS 2 system to a '
        'rosbag2 bag (MCAP storage).')
    parser.add_argument('bag', type=Path, help='bag directory to create')
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument('--all', action='store_true', help='every topic that appears')
    which.add_argument('--topics', nargs='+', metavar='TOPIC', help='these topics')
    parser.add_argument('--scenario', type=Path, help='scenario file to store in the bag')
    parser.add_argument('--flush-period-s', type=float, default=1.0,
                        help='wall seconds between chunks written to disk (default 1)')
    parser.add_argument('--no-tf', action='store_true',
                        help='do not write /tf from the recorded odometry')
    opts = parser.parse_args(argv)
    if opts.bag.exists():
        print(f'trial_recorder: {opts.bag} exists already', file=sys.stderr)
        return 2
    overrides = [
        Parameter('bag_path', value=str(opts.bag)),
        Parameter('all_topics', value=opts.all),
        Parameter('topics', value=opts.topics or ['']),
        Parameter('flush_period_s', value=opts.flush_period_s),
        Parameter('tf_from_odometry', value=not opts.no_tf),
        Parameter('scenario_file', value=str(opts.scenario) if opts.scenario else ''),
        Parameter('command_line', value=' '.join(['trial_recorder', *argv])),
    ]
    # A name of its own: a runner in the same domain drives '/trial_recorder' through its
    # lifecycle, and would drive this one too.
    return run_node(partial(TrialRecorderNode, name=f'trial_recorder_{os.getpid()}',
                            parameter_overrides=overrides), args,
                    start=start_at_once('trial_recorder'))


if __name__ == '__main__':
    sys.exit(main())
