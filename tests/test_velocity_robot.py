"""The velocity-controlled robot without ROS: the wheel-speed PI loop on the true
physics, the physics stepped under a loop, the velocity output's limits, odometry
noise, the scenario key, and the centralized simulation of a velocity swap."""

import math

import pytest
import yaml

from formation_loops.robot_loop import LoopState, RobotLoop, RobotLoopError, load_robot_loop
from formation_lab.scenario import ScenarioError, parse_scenario
from formation_lab.simulation import simulate
from formation_controller.velocity_output import (VelocityLimiter, VelocityLimitError,
                                                  VelocityLimits)
from formation_trials.params import node_params
from robot_sim_node.odometry_noise import NoiseError, OdometryNoise
from robot_sim_node.physics import PhysicalParams, RobotPhysics
from robot_sim_node.wheel_speed_loop import NAME, WheelSpeedPI
from trial_checks import ROOT

ROBOT = PhysicalParams(r=0.15, b=0.75, a=0.3, mc=30.0, mw=1.0, Ic=15.625, Iw=0.005,
                       Im=0.0025, d11=5.0, d22=5.0)
DEFAULTS = {name: default for name, (default, _) in WheelSpeedPI.PARAMETERS.items()}
PERIOD = 0.01
SUBSTEPS = 10


def pi_loop(**changes):
    return WheelSpeedPI({**DEFAULTS, **changes}, ROBOT.r, ROBOT.b, PERIOD / SUBSTEPS)


def run(plant, loop, seconds, set_point=None, brake=False):
    """Step ``plant`` under ``loop`` for ``seconds``; ``[(v, w)]`` after each period."""
    out = []
    for k in range(round(seconds / PERIOD)):
        if set_point is not None:
            loop.set_command(k * PERIOD, set_point)
        plant.step_with_loop(loop.brake if brake else loop.torques, k * PERIOD, PERIOD, SUBSTEPS)
        out.append((plant.v, plant.w))
    return out


def settling_time(values, target, tolerance):
    """First time [s] after which every value stays within ``tolerance`` of ``target``."""
    for k in range(len(values)):
        if all(abs(value - target) <= tolerance for value in values[k:]):
            return (k + 1) * PERIOD
    return math.inf


# --- the wheel-speed loop ---------------------------------------------------------

def test_the_loop_is_registered_under_its_name():
    assert load_robot_loop(NAME) is WheelSpeedPI
    assert WheelSpeedPI.COMMAND_FIELDS == ('v', 'w')


def test_pi_tracks_a_step_in_v_and_w_on_the_true_physics():
    plant = RobotPhysics(ROBOT, 0.0, 0.0, 0.0)
    response = run(plant, pi_loop(), 1.0, set_point=(0.5, 0.8))
    v = [pair[0] for pair in response]
    w = [pair[1] for pair in response]
    print(f'\nstep (0.5 m/s, 0.8 rad/s): v within 1 % after {settling_time(v, 0.5, 0.005):.2f} s, '
          f'w after {settling_time(w, 0.8, 0.008):.2f} s; peaks {max(v):.4f}, {max(w):.4f}')
    assert settling_time(v, 0.5, 0.005) <= 0.2
    assert settling_time(w, 0.8, 0.008) <= 0.2
    assert max(v) <= 0.5 * 1.02 and max(w) <= 0.8 * 1.02
    # The integral removes the steady error the wheel damping would leave.
    assert v[-1] == pytest.approx(0.5, abs=1e-6) and w[-1] == pytest.approx(0.8, abs=1e-6)


def test_a_saturated_step_does_not_wind_up():
    """A 25 N m drive cannot follow a step to 0.5 m/s at once (kp alone asks 133 N m):
    the integral holds while saturated, so the speed does not overshoot (without the
    anti-windup it peaks at 0.60 m/s)."""
    plant = RobotPhysics(ROBOT, 0.0, 0.0, 0.0)
    loop = pi_loop(torque_limit_nm=25.0)
    v = [pair[0] for pair in run(plant, loop, 2.0, set_point=(0.5, 0.0))]
    print(f'\nsaturated step: peak {max(v):.4f} m/s, within 1 % after '
          f'{settling_time(v, 0.5, 0.005):.2f} s')
    assert max(v) <= 0.5 * 1.01
    assert settling_time(v, 0.5, 0.005) <= 0.5
    assert all(abs(i) <= 25.0 for i in (loop.internals()['integral_right'],
                                        loop.internals()['integral_left']))


def test_brake_stops_the_robot():
    plant = RobotPhysics(ROBOT, 0.0, 0.0, 0.0, v=0.8, w=0.5)
    loop = pi_loop()
    loop.set_command(0.0, (0.8, 0.5))
    response = run(plant, loop, 1.0, brake=True)
    v, w = response[-1]
    print(f'\nbrake from (0.8 m/s, 0.5 rad/s): ({v:.2e}, {w:.2e}) after 1 s')
    assert abs(v) < 1e-3 and abs(w) < 1e-3


def test_the_loop_refuses_bad_set_points_and_gains():
    loop = pi_loop()
    with pytest.raises(RobotLoopError, match='non-finite'):
        loop.set_command(0.0, (math.nan, 0.0))
    with pytest.raises(RobotLoopError):
        loop.set_command(0.0, (0.1,))
    with pytest.raises(RobotLoopError, match='kp'):
        pi_loop(kp=-1.0)
    with pytest.raises(RobotLoopError, match='missing'):
        WheelSpeedPI({'kp': 1.0}, ROBOT.r, ROBOT.b, PERIOD / SUBSTEPS)


@pytest.mark.parametrize('set_point', [(20.5, 0.0), (-20.5, 0.0), (0.0, 61.0), (0.0, -1e9)])
def test_a_set_point_beyond_its_bounds_is_refused_and_the_loop_keeps_the_one_it_had(set_point):
    loop, fresh = pi_loop(), pi_loop()
    state = LoopState(0.0, 0.0, 0.0, 0.3, 0.1, 1.0, 2.0)
    for each in (loop, fresh):
        each.set_command(0.0, (0.5, 0.8))
    with pytest.raises(RobotLoopError, match='max_v = 20 m/s or max_w = 60 rad/s'):
        loop.set_command(0.01, set_point)
    assert loop.torques(0.01, state) == fresh.torques(0.01, state)
    # The bounds are the velocity output's limits times ten (2 m/s, 6 rad/s) and
    # parameters of the loop.
    assert (DEFAULTS['max_v'], DEFAULTS['max_w']) == (10 * VelocityLimits().linear_velocity,
                                                      10 * VelocityLimits().angular_velocity)
    pi_loop(max_v=1.0).set_command(0.0, (1.0, 0.0))
    with pytest.raises(RobotLoopError, match='max_w'):
        pi_loop(max_w=0.0)


class HeldTorques(RobotLoop):
    """A loop that asks the same torques every substep, and notes when it was asked."""

    COMMAND_FIELDS = ('tau_right', 'tau_left')

    def __init__(self, torques):
        super().__init__({}, ROBOT.r, ROBOT.b, PERIOD / SUBSTEPS)
        self.values = torques
        self.asked = []

    def set_command(self, t, values):
        self.values = tuple(values)

    def torques(self, t, state):
        self.asked.append((t, state))
        return self.values

    def brake(self, t, state):
        return (0.0, 0.0)


def test_step_with_a_loop_of_held_torques_is_the_plain_step_bit_for_bit():
    plain = RobotPhysics(ROBOT, 1.0, 2.0, 0.3, v=0.4, w=-0.2, torque_limit=30.0)
    looped = RobotPhysics(ROBOT, 1.0, 2.0, 0.3, v=0.4, w=-0.2, torque_limit=30.0)
    loop = HeldTorques((12.5, 40.0))
    for k in range(20):
        plain.step(12.5, 40.0, PERIOD, SUBSTEPS)
        assert looped.step_with_loop(loop.torques, k * PERIOD, PERIOD, SUBSTEPS) == (12.5, 40.0)
    assert looped.state == plain.state
    # Consulted every substep, on the state at its start; the actuator limit still
    # clips, and counts once per substep (one wheel over the limit here).
    assert len(loop.asked) == 20 * SUBSTEPS
    assert [t for t, _ in loop.asked[:3]] == [0.0, 0.001, 0.002]
    assert isinstance(loop.asked[0][1], LoopState) and loop.asked[0][1].v == pytest.approx(0.4)
    assert (plain.torque_limit_hits, looped.torque_limit_hits) == (20, 20 * SUBSTEPS)


# --- the velocity output's limits -------------------------------------------------

def test_limiter_clamps_acceleration_then_velocity_and_passes_what_is_within():
    limiter = VelocityLimiter(VelocityLimits(1.0, 2.0, 3.0, 10.0), PERIOD)
    # From rest: at most 2 m/s^2 * 10 ms and 10 rad/s^2 * 10 ms.
    assert limiter.limit(0.0, 0.5, -1.0) == pytest.approx((0.02, -0.1))
    assert limiter.limit(0.01, 0.03, -0.15) == (0.03, -0.15)
    # A gap of three periods allows three periods' change.
    assert limiter.limit(0.04, 0.5, 0.0) == pytest.approx((0.09, 0.0))
    slow = VelocityLimiter(VelocityLimits(1.0, 0.0, 3.0, 0.0), PERIOD)
    assert slow.limit(0.0, 5.0, -5.0) == (1.0, -3.0)
    unlimited = VelocityLimiter(VelocityLimits(0.0, 0.0, 0.0, 0.0), PERIOD)
    assert unlimited.limit(0.0, 0.1 + 0.2, -7.3) == (0.1 + 0.2, -7.3)
    limiter.reset(0.05)
    assert limiter.limit(0.06, -1.0, 0.0) == pytest.approx((-0.02, 0.0))
    with pytest.raises(VelocityLimitError, match='angular_velocity'):
        VelocityLimits(angular_velocity=-1.0)


# --- odometry noise ---------------------------------------------------------------

def test_odometry_noise_off_changes_nothing_and_on_is_seeded_and_independent_per_robot():
    off = OdometryNoise(0.0, 0.0, 0.0, 0.0, seed=3, robot_id=1)
    sample = (1.0 / 3.0, -2.5, 7.1, 0.4, -0.01)
    assert not off.enabled and off.measure(*sample) == sample

    def draws(seed, robot_id, n=4000):
        noise = OdometryNoise(0.02, 0.01, 0.005, 0.0, seed, robot_id)
        return [noise.measure(*sample) for _ in range(n)]

    first = draws(3, 1)
    assert first == draws(3, 1)
    assert first != draws(3, 2) and first != draws(4, 1)
    for index, std in ((0, 0.02), (1, 0.02), (2, 0.01), (3, 0.005)):
        errors = [row[index] - sample[index] for row in first]
        mean = sum(errors) / len(errors)
        spread = math.sqrt(sum(e * e for e in errors) / len(errors))
        assert abs(mean) < 4 * std / math.sqrt(len(errors))
        assert spread == pytest.approx(std, rel=0.05)
    assert all(row[4] == sample[4] for row in first)   # w: deviation 0, untouched
    with pytest.raises(NoiseError):
        OdometryNoise(-0.1, 0.0, 0.0, 0.0, 0, 1)


# --- the scenario key and the simulation ------------------------------------------

def swap4(**robot_defaults):
    data = yaml.safe_load((ROOT / 'scenarios' / 'swap4.yaml').read_text())
    data['robot_defaults'].update(robot_defaults)
    return data


def test_scenario_output_selects_the_velocity_robot_in_both_nodes_params():
    assert all(spec.output == 'wheel_torque' for spec in parse_scenario(swap4()).robots)
    data = swap4(output='velocity')
    data['robots'][0]['output'] = 'wheel_torque'
    scenario = parse_scenario(data)
    assert [spec.output for spec in scenario.robots] == ['wheel_torque'] + ['velocity'] * 3
    params = node_params(scenario)
    assert params['/robot_1/formation_controller']['output'] == 'wheel_torque'
    assert params['/robot_1/robot_sim']['input'] == 'wheel_torque'
    assert params['/robot_2/formation_controller']['output'] == 'velocity'
    assert params['/robot_2/robot_sim']['input'] == 'velocity'
    with pytest.raises(ScenarioError, match='robot_defaults.output: must be one of '
                                            'wheel_torque, velocity'):
        parse_scenario(swap4(output='effort'))


@pytest.mark.slow
def test_centralized_velocity_swap_crosses_safely():
    """The first 30 s of swap4 with velocity-controlled robots (the crossing is over
    by 25 s): no safety violation, and a clearance close to the torque law's
    (1.61 m; 1.53 m measured here)."""
    data = swap4(output='velocity')
    data['duration_s'] = 30.0
    trace = simulate(parse_scenario(data))
    assert trace.diverged is None
    clearance = min(math.hypot(trace.x[k, i] - trace.x[k, j], trace.y[k, i] - trace.y[k, j])
                    - 2.0 for k in range(len(trace.t)) for i in range(4) for j in range(i + 1, 4))
    print(f'\ncentralized velocity swap4: min clearance {clearance:.3f} m')
    assert clearance > 1.4
