"""``trial_markers``: a live view of a trial for RViz or Foxglove.

Publishes ``/trial/markers`` (``visualization_msgs/MarkerArray``, frame ``map``) a
few times a second from each robot's ``odom`` and the ``/reference``: per robot
its safety circle (a flat cylinder of radius R_i), its heading (an arrow), its id
and its reference slot q_id; one line list of the communication links in range
(j -> i while robot i hears j, the range relay's rule); and the common reference
point. The scenario (radii, offsets) comes from ``scenario_file`` or, when that is
empty, from ``/trial/scenario`` (which ``replay`` republishes from a bag).

Started by the runner with ``--markers`` (a lifecycle node like the others), or
on its own::

    trial_markers [--scenario FILE] [--rate-hz 10]
"""

import argparse
import os
import sys
from functools import partial
from pathlib import Path

from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from formation_tools.bag import SCENARIO_TOPIC
from formation_common import names
from formation_common.bounded_yaml import YamlError, load_yaml_text
from formation_trials.params import dump_params
from formation_lab.scenario import ScenarioError, load_scenario, parse_scenario
from formation_common.codecs import (
    WORLD_FRAME, MessageError, message_type, planar_state, reference_from_msg)
from formation_common.executor import run_node, start_at_once
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import Param, ParameterError, declare
from formation_common.qos import LATCHED_QOS, input_qos
from formation_common.frames import yaw_to_quaternion
from formation_network.radio import hears

MARKER_TOPIC = names.TRIAL_MARKERS.name

#: What a late viewer gets at once: the last picture (transient local, depth 1).
MARKER_QOS = LATCHED_QOS

_PALETTE = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16),
            (0.58, 0.4, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5),
            (0.74, 0.74, 0.13), (0.09, 0.75, 0.81))


def _color(n, alpha=1.0):
    r, g, b = _PALETTE[n % len(_PALETTE)]
    return ColorRGBA(r=r, g=g, b=b, a=alpha)


def marker_array(scenario, states, reference, stamp):
    """The picture of one instant.

    Parameters
    ----------
    scenario : Scenario
    states : dict
        ``{robot id: (x, y, yaw)}`` of the robots heard of so far.
    reference : ReferenceSample or None
    stamp : builtin_interfaces/Time
    """
    out = MarkerArray()

    def marker(ns, marker_id, kind):
        m = Marker(ns=ns, id=marker_id, type=kind, action=Marker.ADD)
        m.header.frame_id = WORLD_FRAME
        m.header.stamp = stamp
        m.pose.orientation.w = 1.0
        out.markers.append(m)
        return m

    for n, spec in enumerate(scenario.robots):
        if spec.id not in states:
            continue
        x, y, yaw = states[spec.id]
        circle = marker('safety_circle', spec.id, Marker.CYLINDER)
        circle.pose.position.x, circle.pose.position.y = x, y
        circle.scale.x = circle.scale.y = 2.0 * spec.safety_radius
        circle.scale.z = 0.02
        circle.color = _color(n, 0.35)
        arrow = marker('heading', spec.id, Marker.ARROW)
        arrow.pose.position.x, arrow.pose.position.y = x, y
        q = arrow.pose.orientation
        q.x, q.y, q.z, q.w = yaw_to_quaternion(yaw)
        arrow.scale.x, arrow.scale.y, arrow.scale.z = spec.safety_radius, 0.1, 0.1
        arrow.color = _color(n)
        label = marker('id', spec.id, Marker.TEXT_VIEW_FACING)
        label.pose.position.x, label.pose.position.y, label.pose.position.z = x, y, 0.5
        label.scale.z = 0.5
        label.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
        label.text = str(spec.id)
        if reference is not None:
            slot = marker('slot', spec.id, Marker.SPHERE)
            slot.pose.position.x = reference.x + spec.offset[0]
            slot.pose.position.y = reference.y + spec.offset[1]
            slot.scale.x = slot.scale.y = slot.scale.z = 0.25
            slot.color = _color(n, 0.8)
    lines = marker('links', 0, Marker.LINE_LIST)
    lines.scale.x = 0.04
    lines.color = ColorRGBA(r=0.6, g=0.6, b=0.6, a=0.8)
    for receiver in scenario.robots:
        for sender in scenario.robots:
            if sender.id == receiver.id or not {sender.id, receiver.id} <= states.keys():
                continue
            if hears(states[receiver.id][:2], states[sender.id][:2], receiver.comm_radius):
                for rid in (sender.id, receiver.id):
                    lines.points.append(Point(x=states[rid][0], y=states[rid][1], z=0.05))
    if reference is not None:
        point = marker('reference', 0, Marker.SPHERE)
        point.pose.position.x, point.pose.position.y = reference.x, reference.y
        point.scale.x = point.scale.y = point.scale.z = 0.35
        point.color = ColorRGBA(r=0.0, g=0.0, b=0.0, a=0.9)
    return out


def write_markers_params(path, scenario_path):
    """The params file of the marker node a trial runner starts."""
    Path(path).write_text(dump_params({'/' + names.MARKERS_NODE: {'ros__parameters': {
        'scenario_file': str(scenario_path)}}}))


class TrialMarkersNode(ProjectNode):
    """Lifecycle node publishing :func:`marker_array` at ``rate_hz`` (wall clock)."""

    def __init__(self, name='trial_markers', **kwargs):
        super().__init__(name, **kwargs)
        self._pub = None

    def parameters(self):
        return [
            Param('scenario_file', '', 'scenario of the trial (empty: from /trial/scenario)'),
            Param('rate_hz', 10.0, 'pictures per wall second', low=0.0, positive=True),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        self._scenario = None
        self._states = {}
        self._stamp = None
        self._reference = None
        self._pub = self.publisher(MarkerArray, MARKER_TOPIC, MARKER_QOS)
        if p['scenario_file']:
            try:
                self._use(load_scenario(Path(p['scenario_file'])))
            except ScenarioError as err:
                raise ParameterError(str(err)) from None
        else:
            # The latched scenario comes at once, before the node is active.
            self.subscribe(String, SCENARIO_TOPIC, self._on_scenario, MARKER_QOS, inactive=True)
        self.create_timer(1.0 / p['rate_hz'], self._publish,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_scenario(self, msg):
        if self._scenario is None:
            try:
                self._use(parse_scenario(load_yaml_text(msg.data, SCENARIO_TOPIC),
                                         source=SCENARIO_TOPIC))
            except (ScenarioError, YamlError) as err:
                self.reject(SCENARIO_TOPIC, str(err))

    def _use(self, scenario):
        self._scenario = scenario
        for spec in scenario.robots:
            self.subscribe(Odometry, self._scenario.robot_names.topic(spec.id, names.ODOM),
                           partial(self._on_odom, spec.id), input_qos(self.mode, 'sensor'))
        self.subscribe(message_type(names.REFERENCE), names.REFERENCE.name, self._on_reference,
                       input_qos(self.mode, 'newest'))

    def _on_odom(self, rid, msg):
        _, x, y, yaw, _, _ = planar_state(msg)
        self._states[rid] = (x, y, yaw)
        self._stamp = msg.header.stamp

    def _on_reference(self, msg):
        try:
            self._reference = reference_from_msg(msg)
        except MessageError as err:
            self.reject(names.REFERENCE.name, str(err))

    def _publish(self):
        if self._scenario is not None and self._states and self._pub.is_activated:
            self._pub.publish(marker_array(self._scenario, self._states, self._reference,
                                           self._stamp))


def main(args=None):
    """Entry point of ``ros2 run formation_trials trial_markers``: with options (or
    none at all) it starts publishing at once; with only ``--ros-args`` it is a
    lifecycle node waiting to be configured."""
    full = args if args is not None else sys.argv
    argv = remove_ros_args(full)[1:]
    if '--ros-args' in full and not argv:
        return run_node(TrialMarkersNode, args)
    parser = argparse.ArgumentParser(prog='trial_markers', description='Publish /trial/markers '
                                     '(MarkerArray) of a running or replayed trial.')
    parser.add_argument('--scenario', type=Path, help='scenario file (default: /trial/scenario)')
    parser.add_argument('--rate-hz', type=float, default=10.0, help='pictures per second')
    opts = parser.parse_args(argv)
    overrides = [Parameter('scenario_file', value=str(opts.scenario or '')),
                 Parameter('rate_hz', value=opts.rate_hz)]
    # A name of its own: a runner in the same domain drives '/trial_markers' through its
    # lifecycle, and would drive this one too.
    return run_node(partial(TrialMarkersNode, name=f'trial_markers_{os.getpid()}',
                            parameter_overrides=overrides), args,
                    start=start_at_once('trial_markers'))


if __name__ == '__main__':
    sys.exit(main())
