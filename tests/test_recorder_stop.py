"""The recorder's stop in one process, driven by hand: it waits for the recorded
topics' publishers to leave, and its own ``/diagnostics`` publisher is none of them."""

import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from formation_common.qos import DIAGNOSTICS_QOS
from formation_trials.recorder import TrialRecorderNode


def test_the_recorder_lingers_for_other_publishers_only(tmp_path):
    """Stopping, it waits up to ``linger_s`` while another node publishes a recorded
    topic (and says so in the bag), not for its own ``/diagnostics`` publisher, which
    lives as long as it does (counted, every trial's bag stayed open for the whole
    ``linger_s``, 3 s)."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    recorder = TrialRecorderNode(context=context, parameter_overrides=[
        Parameter('bag_path', value=str(tmp_path / 'bag')),
        Parameter('topics', value=['/diagnostics']),
        Parameter('types', value=['diagnostic_msgs/msg/DiagnosticArray']),
        Parameter('linger_s', value=1.0)])
    other = rclpy.create_node('other', context=context)
    try:
        executor.add_node(recorder)
        recorder.trigger_configure()
        recorder.trigger_activate()
        assert recorder.lifecycle_state == 'active'
        recorder.before_stop(executor)
        assert recorder._live == set()
        other.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        started = time.monotonic()
        recorder.before_stop(executor)
        assert recorder._live == {'/diagnostics'}
        assert time.monotonic() - started >= 1.0   # it waited the whole linger_s
    finally:
        executor.shutdown()
        other.destroy_node()
        recorder.destroy_node()
        rclpy.shutdown(context=context)
