"""The torque law beside the robot: the same torque as the single-rate law at the
command's instant, the first-order hold after it, the brake, the bounds of a command,
the plugin seam, and the physics stepped with a loop consulted every substep."""

import math

import pytest

from formation_loops.robot_loop import LoopState, RobotLoop, RobotLoopError, load_robot_loop
from formation_controller.law import kinematic_command
from formation_loops.torque_loop import SET_POINT_BOUNDS, FormationTorqueLoop, command_values
from formation_loops.torque_law import KinematicCommand, torque_law
from robot_sim_node.physics import PhysicsError, RobotPhysics
from test_law import GAINS, PHYS, THETA_HAT, group

H = 0.001
BOUNDS = {name: default for name, (default, _, _) in SET_POINT_BOUNDS.items()}
# The test group of test_law is packed closer than any scenario (its commands reach
# |alpha_w| = 2849 rad/s): the law's arithmetic is tested there without the bounds.
WIDE = dict.fromkeys(BOUNDS, 1e9)


def loop_for(rid, theta_hat=None, **bounds):
    config = {'L_diag': list(GAINS.L_diag), 'gamma_diag': list(GAINS.gamma_diag),
              'theta_hat0': list(theta_hat or THETA_HAT[rid]), 'hold_s': 0.04,
              **(bounds or WIDE)}
    return FormationTorqueLoop(config, PHYS.r, PHYS.b, H)


def loop_state(st, w1=0.0, w2=0.0):
    return LoopState(st.x, st.y, st.phi, st.v, st.w, w1, w2)


def commands_at(t):
    _, states, locals_, outs = group(t)
    commands = {rid: kinematic_command(loc, [locals_[p.id].shared for p in loc.pairs], GAINS)
                for rid, loc in locals_.items()}
    return states, commands, outs


def test_loop_torque_at_the_commands_instant_is_the_single_rate_torque_bit_for_bit():
    states, commands, outs = commands_at(0.4)
    for rid, command in commands.items():
        loop = loop_for(rid)
        loop.set_command(0.4, command_values(command))
        tau = loop.torques(0.4, loop_state(states[rid]))
        assert tau == (outs[rid].tau_right, outs[rid].tau_left)
        # ... and the estimate advanced by one loop step of the same update law.
        assert loop.theta_hat == tuple(th + H * d for th, d in
                                       zip(THETA_HAT[rid], outs[rid].theta_hat_dot))
        assert loop.internals() == {**{f'theta_hat_{n}': v for n, v in enumerate(loop.theta_hat)},
                                    'estimate_restarts': 0.0}


def test_between_commands_the_alphas_are_held_to_first_order():
    states, commands, _ = commands_at(0.0)
    command = commands[2]
    loop = loop_for(2)
    loop.set_command(0.0, command_values(command))
    st = states[2]
    theta = loop.theta_hat
    t = 0.013
    tau = loop.torques(t, loop_state(st))
    held = KinematicCommand(alpha_v=command.alpha_v + command.alpha_v_dot * t,
                            alpha_w=command.alpha_w + command.alpha_w_dot * t,
                            alpha_v_dot=command.alpha_v_dot, alpha_w_dot=command.alpha_w_dot,
                            kappa=command.kappa, phi_e=command.phi_e)
    expected = torque_law(st.v, st.w, st.phi, held, GAINS.L_diag, GAINS.gamma_diag, PHYS.r,
                          PHYS.b, theta)
    assert tau == (expected.tau_right, expected.tau_left)
    # The hold is what it is meant to be: the alphas a command at t would send, to
    # first order (the robots of the test group move on arcs): the error shrinks
    # fourfold when the gap is halved.
    for name in ('alpha_v', 'alpha_w'):
        def error(gap):
            sent = getattr(command, name) + getattr(command, name + '_dot') * gap
            return abs(sent - getattr(commands_at(gap)[1][2], name))
        assert error(t / 2) / error(t) == pytest.approx(0.25, abs=0.03)


def test_a_late_command_is_extrapolated_no_further_than_the_hold():
    states, commands, _ = commands_at(0.0)
    late, held = loop_for(3), loop_for(3)
    late.set_command(0.0, command_values(commands[3]))
    held.set_command(0.0, command_values(commands[3]))
    state = loop_state(states[3])
    assert late.torques(0.25, state) == held.torques(0.04, state)
    assert late.torques(0.03, state) != held.torques(0.04, state)


def test_the_velocity_set_point_is_the_held_alphas_of_a_velocity_controlled_robot():
    loop = loop_for(2)
    with pytest.raises(RobotLoopError, match='no command'):
        loop.velocities(0.0)
    loop.set_command(1.0, (0.5, -0.2, 2.0, 1.0, 0.0, 0.0, 0.0))
    assert loop.velocities(1.01) == pytest.approx((0.52, -0.19))
    # Extrapolated no further than hold_s (0.04 s here).
    assert loop.velocities(3.0) == pytest.approx((0.58, -0.16))


def test_an_estimate_that_overflows_brakes_and_restarts_instead_of_reaching_the_physics():
    loop = loop_for(4)
    loop.set_command(0.0, (0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    loop.torques(0.0, LoopState(0.0, 0.0, 0.0, 0.5, 0.9, 0.0, 0.0))
    assert loop.theta_hat != THETA_HAT[4]
    # w^2 overflows in Phi: the step brakes and the estimate starts again.
    spinning = LoopState(0.0, 0.0, 0.0, 0.5, 1e160, 0.0, 0.0)
    assert loop.torques(0.001, spinning) == loop.brake(0.001, spinning)
    assert loop.theta_hat == THETA_HAT[4]
    assert loop.internals()['estimate_restarts'] == 1.0


def test_a_loop_without_a_command_refuses_torques_and_brakes():
    loop = loop_for(1)
    state = LoopState(0.0, 0.0, 0.0, 0.5, -0.2, 0.0, 0.0)
    with pytest.raises(RobotLoopError, match='no command'):
        loop.torques(0.0, state)
    theta = loop.theta_hat
    assert loop.brake(0.0, state) == pytest.approx(
        ((-20.0 * 0.5 + 0.75 * 15.0 * 0.2) / 0.15, (-20.0 * 0.5 - 0.75 * 15.0 * 0.2) / 0.15))
    assert loop.theta_hat == theta


def test_brake_brings_a_fast_spinning_robot_to_rest_and_never_adds_energy():
    plant = RobotPhysics(PHYS, 0.0, 0.0, 0.3, v=1.5, w=-2.0)
    loop = loop_for(1)
    energies = []
    for k in range(300):
        plant.step_with_loop(loop.brake, k * 0.01, 0.01, 10)
        p = plant.params
        w1, w2 = plant.state.omega_right, plant.state.omega_left
        energies.append(0.5 * (p.m11 * (w1 * w1 + w2 * w2) + 2.0 * p.m12 * w1 * w2))
    assert all(b <= a for a, b in zip(energies, energies[1:]))
    assert abs(plant.v) < 1e-6 and abs(plant.w) < 1e-6


@pytest.mark.parametrize('values, match', [
    ((0.1,) * 6, 'has 7 values'), ((0.1, math.nan, 0, 0, 0, 0, 0), 'non-finite'),
    ((20.5, 0, 0, 0, 0, 0, 0), r'\|alpha_v\| = 20.5 m/s is beyond max_alpha_v = 20'),
    ((0, -61.0, 0, 0, 0, 0, 0), r'\|alpha_w\| = 61 rad/s is beyond max_alpha_w = 60'),
    ((0, 0, 101.0, 0, 0, 0, 0), 'max_alpha_v_dot = 100'),
    ((0, 0, 0, -1e4, 0, 0, 0), 'max_alpha_w_dot = 1000'),
    ((0, 0, 0, 0, 0, -1001.0, 0), r'\|kappa_x and kappa_y\| = 1001 is beyond max_kappa')])
def test_bad_commands_are_refused_and_the_loop_keeps_the_one_it_had(values, match):
    # Robot 3 at 0.4 s is within the default bounds (|kappa_x| 119, |alpha_w_dot| 19).
    states, commands, _ = commands_at(0.4)
    loop, fresh = loop_for(3, **BOUNDS), loop_for(3, **BOUNDS)
    for each in (loop, fresh):
        each.set_command(0.4, command_values(commands[3]))
    with pytest.raises(RobotLoopError, match=match):
        loop.set_command(0.42, values)
    state = loop_state(states[3])
    assert loop.torques(0.42, state) == fresh.torques(0.42, state)


def test_a_command_at_its_bounds_is_taken_and_a_bound_must_be_positive():
    loop = loop_for(1, **{**BOUNDS, 'max_alpha_v': 0.5, 'max_kappa': 2.0})
    loop.set_command(0.0, (0.5, 0.0, 0.0, 0.0, -2.0, 2.0, 0.0))
    with pytest.raises(RobotLoopError, match='max_alpha_v = 0.5'):
        loop.set_command(0.0, (0.5000001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(RobotLoopError, match='max_kappa'):
        loop_for(1, **{**BOUNDS, 'max_kappa': 0.0})


@pytest.mark.parametrize('change, match', [
    ({'L_diag': [20.0]}, 'L_diag must be 2'), ({'gamma_diag': [2.0] * 5 + [0.0]}, 'gamma_diag'),
    ({'theta_hat0': [0.0] * 5 + [math.inf]}, 'theta_hat0'), ({'hold_s': 0.0}, 'hold_s'),
    ({'L_diag': None}, None)])
def test_bad_loop_parameters_are_refused(change, match):
    config = {'L_diag': [20.0, 20.0], 'gamma_diag': [2.0] * 6, 'theta_hat0': [0.0] * 6,
              'hold_s': 0.04, **BOUNDS}
    config.update(change)
    if change == {'L_diag': None}:
        del config['L_diag']
        match = 'missing parameters'
    with pytest.raises(RobotLoopError, match=match):
        FormationTorqueLoop(config, 0.15, 0.75, H)
    with pytest.raises(RobotLoopError, match='period_s must be'):
        FormationTorqueLoop({'L_diag': [20.0, 20.0], 'gamma_diag': [2.0] * 6,
                             'theta_hat0': [0.0] * 6, 'hold_s': 0.04, **BOUNDS}, 0.15, 0.75,
                            0.0)


def test_the_loop_is_installed_under_its_name_in_the_entry_point_group():
    cls = load_robot_loop('formation_torque')
    assert cls is FormationTorqueLoop and issubclass(cls, RobotLoop)
    with pytest.raises(RobotLoopError, match='no robot loop named'):
        load_robot_loop('no_such_loop')


# --- the physics with a loop consulted every substep -------------------------------

def test_a_loop_holding_one_torque_gives_the_held_torque_step_bit_for_bit():
    held = RobotPhysics(PHYS, 1.0, 2.0, 0.3, v=0.4, w=0.2, torque_limit=5.0)
    looped = RobotPhysics(PHYS, 1.0, 2.0, 0.3, v=0.4, w=0.2, torque_limit=5.0)
    held.step(7.0, -3.0, 0.02, 20)
    first = looped.step_with_loop(lambda t, s: (7.0, -3.0), 0.0, 0.02, 20)
    assert first == (7.0, -3.0)
    assert (looped.state, looped.v, looped.w) == (held.state, held.v, held.w)
    # Clipped at every substep, and counted so.
    assert (held.torque_limit_hits, looped.torque_limit_hits) == (1, 20)


def test_the_loop_is_consulted_at_each_substep_start_on_the_current_state():
    plant = RobotPhysics(PHYS, 0.0, 0.0, 0.0, v=1.0)
    seen = []

    def torques(t, state):
        seen.append((t, state))
        return (-2.0, -2.0) if len(seen) > 2 else (1.0, 1.0)

    first = plant.step_with_loop(torques, 0.5, 0.004, 4)
    assert first == (1.0, 1.0)
    assert [t for t, _ in seen] == [0.5 + n * 0.001 for n in range(4)]
    assert seen[0][1] == LoopState(0.0, 0.0, 0.0, 1.0, 0.0, 1.0 / PHYS.r, 1.0 / PHYS.r)
    assert [s.x for _, s in seen] == sorted(s.x for _, s in seen) and seen[3][1].x > 0.0
    assert plant.loop_state().x > seen[3][1].x


def test_a_non_finite_loop_torque_leaves_the_state_as_it_was():
    plant = RobotPhysics(PHYS, 0.0, 0.0, 0.0, v=1.0)
    before = plant.loop_state()
    answers = iter([(1.0, 1.0), (math.nan, 0.0)])
    with pytest.raises(PhysicsError, match='tau_right'):
        plant.step_with_loop(lambda t, s: next(answers), 0.0, 0.002, 2)
    assert plant.loop_state() == before and plant.torque_limit_hits == 0


# --- what the nodes are told ---------------------------------------------------------

def test_params_carry_the_loop_to_the_dynamics_and_the_realization_to_the_controllers():
    from formation_trials.params import node_params
    from formation_lab.scenario import load_scenario
    from trial_checks import ROOT
    live = node_params(load_scenario(ROOT / 'scenarios' / 'swap4_realtime.yaml'), 'realtime')
    sim, ctrl = live['/robot_2/robot_sim'], live['/robot_2/formation_controller']
    assert sim['robot_loop.type'] == 'formation_torque'
    assert sim['robot_loop.L_diag'] == [20.0, 20.0] and sim['robot_loop.gamma_diag'] == [2.0] * 6
    assert sim['robot_loop.theta_hat0'] == [0.0] * 6 and sim['robot_loop.hold_s'] == 0.04
    assert all(sim[f'robot_loop.{name}'] == value for name, value in BOUNDS.items())
    assert sim['torque_sanity_bound_nm'] == 1e6
    assert sim['integration_step_s'] == 0.001
    assert set(FormationTorqueLoop.PARAMETERS) == {
        key.split('.', 1)[1] for key in sim if key.startswith('robot_loop.')} - {'type'}
    assert (ctrl['torque_loop.at'], ctrl['neighbour_prediction']) == ('robot', True)
    default = node_params(load_scenario(ROOT / 'scenarios' / 'swap4.yaml'))
    assert not any(key.startswith('robot_loop.') for key in default['/robot_2/robot_sim'])
    assert default['/robot_2/formation_controller']['torque_loop.at'] == 'controller'
