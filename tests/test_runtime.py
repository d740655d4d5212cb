"""The controller runtime (formation_controller.runtime), in-process: fed events as
a controller node feeds it, the way diff_drive_controller's tests call
``update(time, period)``. Lockstep phases wait for their inputs in any order and
keep the first value of a period; the stop rules (a neighbour within a_ij, a
non-finite command, a stale reference, no own state) command the documented safe
action once per episode; the torque loop at the robot gets the kinematic command."""

import dataclasses
import math

import numpy as np
import pytest

from formation_controller.runtime import (
    STAND_STILL, Broadcast, ControllerRuntime, Internals, Log, LoopCommand, NoStateCommand,
    Refusal, RuntimeConfig, Stopped, WheelCommand)
from formation_lab.scenario import load_scenario
from formation_loops.torque_law import stopping_torques
from trial_checks import PERIOD, ROOT, runtimes, start_state


@pytest.fixture(scope='module')
def swap4():
    return load_scenario(ROOT / 'scenarios' / 'swap4.yaml')


def kinds(items):
    return [type(item).__name__ for item in items]


def test_lockstep_phase_1_waits_for_its_inputs_in_any_order_and_phase_2_for_the_broadcasts(
        swap4):
    ref = swap4.reference.sample(0.0)
    s1, s2 = (start_state(spec) for spec in swap4.robots[:2])
    for order in (('own', 'reference', 'states'), ('states', 'own', 'reference'),
                  ('reference', 'states', 'own')):
        runtime, _ = runtimes(swap4)
        events = {'own': (0.0, s1), 'reference': (0.0, ref), 'states': [(0.0, 2, s2)]}
        said = [runtime.handle(0.0, what, events[what]) for what in order]
        assert said[:2] == [[], []] and kinds(said[2]) == ['Broadcast']
    broadcast = said[2][0]
    assert (broadcast.t, broadcast.state) == (0.0, s1)
    assert broadcast.reference == (ref.x + swap4.robots[0].offset[0],
                                   ref.y + swap4.robots[0].offset[1])
    # Robot 2's broadcast of the period closes it: the command, then the internals.
    _, other = runtimes(swap4)
    for what, value in (('own', (0.0, s2)), ('reference', (0.0, ref))):
        other.handle(0.0, what, value)
    theirs, = other.handle(0.0, 'states', [(0.0, 1, s1)])
    done = runtime.handle(0.0, 'broadcasts', [(0.0, s2, theirs.reference, theirs.shared)])
    assert kinds(done) == ['WheelCommand', 'Internals'] and runtime.k == 1
    command, internals = done
    assert (command.tau_right, command.tau_left) == (internals.out.tau_right,
                                                     internals.out.tau_left)
    assert all(map(math.isfinite, (command.tau_right, command.tau_left)))
    assert [kn.neighbour.id for kn in runtime.known] == [2]


def test_lockstep_keeps_the_first_value_of_a_period_and_refuses_other_periods(swap4):
    runtime, _ = runtimes(swap4)
    s1 = start_state(swap4.robots[0])
    assert runtime.handle(0.0, 'own', (0.0, s1)) == []
    assert runtime.handle(0.0, 'own', (0.0, s1)) == []  # a repeat
    moved = dataclasses.replace(s1, x=s1.x + 1.0)
    refused, = runtime.handle(0.0, 'own', (0.0, moved))
    assert isinstance(refused, Refusal) and 'second, different' in refused.reason
    refused, = runtime.handle(0.0, 'reference', (0.02, swap4.reference.sample(0.02)))
    assert refused.what == 'reference' and 'future period' in refused.reason
    refused, = runtime.handle(0.0, 'states', [(0.5, 2, s1)])
    assert refused.what == 'states' and 'after the period now' in refused.reason


def test_a_neighbour_within_a_stops_the_robot_once_and_the_law_runs_again(swap4):
    runtime, _ = runtimes(swap4)
    s1 = start_state(swap4.robots[0])
    a = swap4.pair(1, 2).a
    touching = dataclasses.replace(s1, x=s1.x + 0.5 * a)
    said = []
    # Robot 2 within a_ij twice, then out of hearing (nothing remembered: it sent no
    # broadcast).
    for k, heard in enumerate(([(0.0, 2, touching)], [(PERIOD, 2, touching)], [])):
        t = k * PERIOD
        runtime.handle(t, 'own', (t, s1))
        runtime.handle(t, 'reference', (t, swap4.reference.sample(t)))
        broadcast, = runtime.handle(t, 'states', heard)
        said.append(runtime.handle(t, 'broadcasts', []))
    assert isinstance(broadcast, Broadcast)
    for stopped in said[:2]:
        assert kinds(stopped) in (['Log', 'Stopped', 'WheelCommand'], ['Stopped', 'WheelCommand'])
        command = stopped[-1]
        assert (command.tau_right, command.tau_left) == stopping_torques(
            s1.v, s1.w, swap4.controller.L_diag, swap4.robots[0].physical.r,
            swap4.robots[0].physical.b)
    assert kinds(said[0])[0] == 'Log' and kinds(said[1])[0] == 'Stopped'  # said once
    assert said[0][1].kind == 'safety violation'
    assert [item.text for item in said[2] if isinstance(item, Log)] == ['law running again']
    assert isinstance(said[2][-1], Internals)


def test_a_non_finite_command_never_leaves_and_the_estimate_stays(swap4):
    runtime, _ = runtimes(swap4)
    absurd = dataclasses.replace(start_state(swap4.robots[0]), v=1e300)
    before = tuple(runtime.law.theta_hat)
    runtime.handle(0.0, 'own', (0.0, absurd))
    runtime.handle(0.0, 'reference', (0.0, swap4.reference.sample(0.0)))
    runtime.handle(0.0, 'states', [])
    done = runtime.handle(0.0, 'broadcasts', [])
    stopped = next(item for item in done if isinstance(item, Stopped))
    assert stopped.kind == 'law error' and 'non-finite' in stopped.detail
    command = done[-1]
    assert isinstance(command, WheelCommand) and all(
        map(math.isfinite, (command.tau_right, command.tau_left)))
    assert tuple(runtime.law.theta_hat) == before


def realtime_runtime(swap4, **options):
    runtime, _ = runtimes(swap4, 'realtime', reference_timeout_s=0.5, state_timeout_s=0.5,
                          **options)
    return runtime


def test_realtime_runs_both_phases_on_each_own_state_and_stops_on_a_stale_reference(swap4):
    runtime = realtime_runtime(swap4)
    s1 = start_state(swap4.robots[0])
    assert runtime.handle(10.0, 'reference', (0.0, swap4.reference.sample(0.0))) == []
    assert runtime.handle(10.0, 'own', (None, 3.0, s1)) == []  # no trial time yet
    done = runtime.handle(10.1, 'own', (0.1, 3.1, s1))
    assert kinds(done) == ['Broadcast', 'WheelCommand', 'Internals']
    assert done[1].stamp == 3.1 and done[0].t == done[2].t == 0.1
    stale = runtime.handle(10.7, 'own', (0.7, 3.7, s1))
    assert kinds(stale) == ['Log', 'Stopped', 'WheelCommand']
    assert stale[1].kind == 'stale reference' and stale[2].stamp == 3.7


def test_realtime_runs_the_law_once_per_control_period_whatever_the_odometry_rate(swap4):
    """A driver's odometry at 200 Hz (and one at a rate that does not divide the
    period) runs the law at the control rate, on the first state due."""
    period = swap4.control_period_s
    s1 = start_state(swap4.robots[0])
    for odom_period in (period / 4, period / 1.2, period):
        runtime = realtime_runtime(swap4)
        runs = []
        for n in range(round(2.0 / odom_period)):
            t = n * odom_period
            runtime.handle(t, 'reference', (t, swap4.reference.sample(t)))
            if any(isinstance(item, Internals) for item in
                   runtime.handle(t, 'own', (t, t, s1))):
                runs.append(t)
        gaps = np.diff(runs)
        assert abs(len(runs) - 2.0 / period) <= 1, odom_period
        assert gaps.max() <= period + odom_period + 1e-9 and gaps.min() >= period / 2 - 1e-9
    # A gap longer than a period: the grid starts again from the state that ends it.
    runtime = realtime_runtime(swap4)
    assert runtime.due(0.0) and not runtime.due(0.004) and runtime.due(3.0)
    assert not runtime.due(3.0 + 0.4 * period) and runtime.due(3.0 + period)
    # Time gone back (a paused trial's origin moved): the grid starts again.
    assert runtime.due(1.0) and not runtime.due(1.0 + 0.4 * period)


def test_realtime_without_own_states_commands_the_no_state_action_stamped_as_the_last(swap4):
    runtime = realtime_runtime(swap4)
    s1 = start_state(swap4.robots[0])
    runtime.handle(10.0, 'reference', (0.0, swap4.reference.sample(0.0)))
    runtime.handle(10.0, 'own', (0.0, 3.0, s1))
    assert runtime.handle(10.4, 'tick', None) == []
    first = runtime.handle(10.6, 'tick', None)
    assert kinds(first) == ['Log', 'NoStateCommand'] and first[1] == NoStateCommand(3.0)
    assert runtime.handle(10.8, 'tick', None) == [NoStateCommand(3.0)]  # said once
    assert runtime.stopped_reason == 'stale state'


def test_with_the_loop_at_the_robot_the_command_is_kinematic_and_a_stop_stands_still(swap4):
    runtime = realtime_runtime(swap4, at_robot=True)
    s1 = start_state(swap4.robots[0])
    runtime.handle(10.0, 'reference', (0.0, swap4.reference.sample(0.0)))
    done = runtime.handle(10.0, 'own', (0.0, 3.0, s1))
    command = next(item for item in done if isinstance(item, LoopCommand))
    assert command.t == 0.0 and len(command.values) == len(STAND_STILL)
    assert any(value != 0.0 for value in command.values)
    internals = done[-1]
    assert internals.theta_hat_used == (0.0,) * 6  # the loop owns Theta_hat
    stale = runtime.handle(11.0, 'own', (1.0, 4.0, s1))
    assert stale[-1] == LoopCommand(1.0, STAND_STILL)


def test_an_unknown_event_is_a_programming_error(swap4):
    with pytest.raises(ValueError, match='no event'):
        runtimes(swap4)[0].handle(0.0, 'odometry', None)
    with pytest.raises(ValueError, match='mode'):
        ControllerRuntime(None, None, RuntimeConfig('sim', PERIOD, False, ((1, 1), 0.1, 0.5)))
