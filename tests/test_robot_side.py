"""What happens beside the motors (formation_robot.robot_side), in-process, the way
diff_drive_controller's tests call ``update(time, period)``: lockstep, a period's
command gives its drive, a refused one the last accepted while fresh, then the stale
action; realtime, order, freshness and its two log lines; the stop gate outranks
every command until every stop is released; a second publisher brakes for good;
with a loop, its set points and its brake."""

import pytest

from formation_loops.robot_loop import RobotLoop, RobotLoopError
from formation_robot.robot_side import COAST, Drive, RobotSide

PERIOD = 0.02
BOUND = 100.0


class Loop(RobotLoop):
    """A loop that refuses a set point beyond 1 and remembers the last it took."""
    COMMAND_FIELDS = ('v',)

    def set_command(self, t, values):
        if abs(values[0]) > 1.0:
            raise RobotLoopError(f'v = {values[0]} beyond 1')
        self.taken = (t, values)

    def torques(self, t, state):
        return (1.0, 1.0)

    def brake(self, t, state):
        return (-1.0, -1.0)


#: What a drive of :class:`Loop` applies: its torques, or its brake.
TORQUES = ((1.0, 1.0), False)
BRAKE = ((-1.0, -1.0), True)


def applied(drive):
    """What ``drive`` of :class:`Loop` gives the motors, and whether it is the stop."""
    return drive.loop(0.0, None), drive.stopping


def lockstep(loop=None, timeout_periods=2):
    return RobotSide('lockstep', PERIOD, BOUND, timeout_periods, loop)


def step(side, value):
    """Period ``side.k``'s command ``value``: the refusal and the drive; the period done."""
    refused, drive = side.command(0.0, side.k * PERIOD, value)
    side.advanced()
    return refused, drive


def test_lockstep_a_refused_torque_gives_the_last_accepted_while_fresh_then_coasting():
    side = lockstep()
    assert step(side, (3.0, 4.0)) == (None, Drive(torques=(3.0, 4.0)))
    outcomes = [step(side, (1e9, 0.0)) for _ in range(3)]
    assert [drive for _, drive in outcomes] == [Drive(torques=(3.0, 4.0))] * 2 + [COAST]
    assert 'beyond the sanity bound' in outcomes[0][0]
    assert outcomes[0][0].endswith('the last accepted command holds')
    assert outcomes[2][0].endswith('no fresh command: zero torque')


def test_lockstep_a_command_for_another_period_is_refused_and_does_not_step():
    side = lockstep()
    refused, drive = side.command(0.0, 3 * PERIOD, (1.0, 1.0))
    assert drive is None and 'the period now is t = 0.000 s' in refused
    assert side.k == 0


def test_the_stop_gate_outranks_every_command_until_every_stop_is_released():
    side = lockstep()
    assert side.stop('/robot_1/safety_stop', True)[0] == 'error'
    assert side.stop('/robot_1/safety_stop', True) is None  # said once
    assert side.stop('/e_stop', True)[0] == 'error'
    assert step(side, (3.0, 4.0))[1] == COAST
    level, line = side.stop('/e_stop', False)
    assert level == 'warning' and 'still stopped by /robot_1/safety_stop' in line
    assert step(side, (3.0, 4.0))[1] == COAST
    assert 'commands are applied again' in side.stop('/robot_1/safety_stop', False)[1]
    assert step(side, (3.0, 4.0))[1] == Drive(torques=(3.0, 4.0))


def test_a_second_publisher_brakes_for_good():
    loop = Loop({}, 0.15, 0.75, 0.001)
    side = lockstep(loop)
    assert applied(step(side, (0.5,))[1]) == TORQUES
    side.braking = True
    assert applied(step(side, (0.5,))[1]) == BRAKE


class Diverging(Loop):
    """A loop whose torques went beyond every bound, and whose brake did too."""

    def torques(self, t, state):
        return (1e12, float('nan'))

    def brake(self, t, state):
        return (-1e9, float('inf'))


def test_a_loop_beyond_the_sanity_bound_brakes_for_good_held_to_the_bound_said_once():
    side = lockstep(Diverging({}, 0.15, 0.75, 0.001))
    _, drive = step(side, (0.5,))
    assert side.divergence_news() is None
    assert drive.loop(0.1, None) == (-BOUND, 0.0)
    assert side.braking and 'beyond the sanity bound' in side.diverged
    level, line = side.divergence_news()
    assert level == 'error' and line.startswith('the loop diverged at t = 0.100 s')
    assert side.divergence_news() is None
    assert applied(step(side, (0.5,))[1]) == ((-BOUND, 0.0), True)


def test_with_a_loop_a_refused_set_point_leaves_it_the_one_it_had_and_then_it_brakes():
    loop = Loop({}, 0.15, 0.75, 0.001)
    side = lockstep(loop, timeout_periods=1)
    assert applied(step(side, (0.5,))[1]) == TORQUES
    refused, drive = step(side, (5.0,))
    assert 'beyond 1' in refused and applied(drive) == TORQUES
    assert loop.taken == (0.0, (0.5,))
    refused, drive = step(side, (5.0,))
    assert applied(drive) == BRAKE and refused.endswith('the loop brakes')


def test_realtime_order_and_freshness_with_one_line_each_way():
    side = RobotSide('realtime', PERIOD, BOUND, 10)
    assert side.drive(0.0) == (COAST, None)  # nothing came yet: coasting, unsaid
    assert side.command(1.0, 5.0, (2.0, 2.0)) == (None, None)
    assert side.drive(1.1) == (Drive(torques=(2.0, 2.0)), None)
    refused, _ = side.command(1.1, 4.9, (9.0, 9.0))
    assert 'older than the last' in refused
    refused, _ = side.command(1.1, 9.0, (9.0, 9.0))
    assert 'after the last taken' in refused
    refused, _ = side.command(1.1, 5.01, (1e9, 0.0))
    assert refused.endswith('the last accepted command holds while fresh')
    drive, said = side.drive(1.3)
    assert drive == COAST and said[0] == 'warning' and 'no command for 0.200 s' in said[1]
    assert side.drive(1.4) == (COAST, None)
    side.command(1.5, 5.5, (1.0, -1.0))
    assert side.drive(1.5) == (Drive(torques=(1.0, -1.0)), ('info', 'commands fresh again'))


def test_a_mode_it_does_not_know_is_refused():
    with pytest.raises(ValueError, match='mode'):
        RobotSide('sim', PERIOD, BOUND)


def test_realtime_after_a_pause_the_commands_on_the_new_time_are_in_order():
    """A pause moves the trial's start 2 s later: the last command, of t = 5.0 on the
    old time, is one of t = 3.0 on the new; the next, of t = 3.02, is taken, and one
    still stamped on the old time is refused (ahead)."""
    side = RobotSide('realtime', PERIOD, BOUND, 10)
    assert side.command(1.0, 5.0, (2.0, 2.0)) == (None, None)
    side.trial_time_moved(2.0)
    assert side.command(1.02, 3.02, (1.0, 1.0)) == (None, None)
    assert side.drive(1.03) == (Drive(torques=(1.0, 1.0)), None)
    refused, _ = side.command(1.04, 5.04, (9.0, 9.0))
    assert 'after the last taken' in refused
