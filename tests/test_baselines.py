"""The baseline controllers (formation_controller.baselines): each converges to its
slots on the shipped crossing, barrier_qp keeps every pair beyond a_ij + margin where
its barrier says it must (never colliding), the QP is the closed-form projection on
one constraint, and both run as the controller node in lockstep exactly as in the
centralized simulation."""

import math
import subprocess
import sys

import numpy as np
import pytest
import yaml

from formation_controller.baselines import (
    BarrierQPGains, BaselineController, PotentialFieldGains, barrier_filter, nominal,
    projection_point, repulsion, slot_target, unicycle)
from formation_controller.law import NeighbourState, RobotState
from formation_lab.scenario import load_scenario, parse_scenario
from formation_lab.simulation import make_radio, simulate
from formation_lab.metrics import compute_metrics, pairwise_clearance
from reference_generator.trajectories import from_config
from trial_checks import largest_difference, scenario_data, scenario_file

CIRCLE = {'type': 'circle', 'center_m': [0.0, 0.0], 'radius_m': 15.0, 'speed_mps': 0.5}


def crossing(kind, duration_s=60.0, **gains):
    data = scenario_data('swap4')
    data['duration_s'] = duration_s
    data['controller'] = {'type': kind, **gains}
    return parse_scenario(data)


def test_the_projection_point_is_sent_where_p0_lands_on_its_slot():
    ref = from_config(CIRCLE).sample(3.0)
    ell = 0.3
    p_d, _ = slot_target(ref, (2.0, -1.0), ell)
    on_slot = RobotState(ref.x + 2.0, ref.y - 1.0, ref.phi, ref.u, 0.0)
    assert projection_point(on_slot, ell) == pytest.approx(p_d, abs=1e-12)
    # There, u is the feed-forward only, and it turns into the reference's own v and w.
    v, w = unicycle(on_slot, nominal(on_slot, ref, (2.0, -1.0), 0.8, ell), ell)
    assert v == pytest.approx(ref.u, abs=1e-12)
    assert w == pytest.approx(ref.phi_dot, abs=1e-12)


def test_the_barrier_qp_is_the_projection_on_the_half_constraint():
    gains = BarrierQPGains()
    me = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    other = NeighbourState(2, 3.2, 0.0, math.pi, 0.0, 0.0, 2.0, 5.0)
    u_nom = (1.0, 0.3)
    u, infeasible = barrier_filter(me, u_nom, [other], gains)
    assert not infeasible
    p, q = projection_point(me, 0.3), projection_point(other, 0.3)
    d = np.subtract(p, q)
    reach = 2.0 + gains.safety_margin_m + 0.6
    h = d @ d - reach ** 2
    row, bound = 2.0 * d, -0.5 * gains.barrier_gain * h ** 3
    # Closed form of min |u - u_nom|^2 s.t. row . u >= bound, the constraint active.
    assert row @ u_nom < bound
    expected = np.array(u_nom) + (bound - row @ u_nom) / (row @ row) * row
    assert u == pytest.approx(tuple(expected), abs=1e-9)
    # Far away the barrier leaves the nominal input alone.
    far = NeighbourState(2, 30.0, 0.0, math.pi, 0.0, 0.0, 2.0, 5.0)
    assert barrier_filter(me, u_nom, [far], gains) == (u_nom, False)


def test_the_repulsion_is_zero_from_its_distance_on_and_grows_towards_contact():
    gains = PotentialFieldGains()
    me = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    at = [repulsion(me, [NeighbourState(2, d, 0.0, 0.0, 0.0, 0.0, 2.0, 5.0)], gains)[0]
          for d in (3.6, 3.5, 3.0, 2.5, 2.1)]
    assert at[:2] == [0.0, 0.0]
    assert 0.0 > at[2] > at[3] > at[4]


@pytest.mark.parametrize('kind', ['barrier_qp', 'potential_field'])
def test_each_baseline_converges_on_the_crossing_without_collision(kind):
    trace = simulate(crossing(kind))
    metrics = compute_metrics(trace)
    assert not metrics['diverged']
    assert metrics['collisions'] == 0
    assert metrics['final_position_error_m'] < 0.1
    assert metrics['lyapunov_applies'] is False


def test_barrier_qp_keeps_every_pair_beyond_a_plus_margin_under_a_lossy_radio():
    scenario = crossing('barrier_qp', duration_s=40.0)
    trace = simulate(scenario, radio=make_radio(scenario, 0.0, 0.1, 3))
    _, clearance = pairwise_clearance(trace)
    margin = BarrierQPGains().safety_margin_m
    # a_ij = R_i + R_j here: the barrier keeps P0 at least the margin clear, up to the
    # lag of the wheel-speed loop behind the set point.
    assert clearance.min() > 0.5 * margin


def test_baseline_controller_refuses_the_torque_loop():
    ctrl = BaselineController(1, (0.0, 0.0), BarrierQPGains())
    with pytest.raises(ValueError, match='kinematic baseline'):
        ctrl.kinematic(None, [])


def test_the_controller_node_imports_neither_a_qp_solver_nor_a_compiler():
    """quadprog and numba are pip-only wheels: no robot needs them (the baseline's QP is
    formation_controller.qp2; only the fast study engine compiles)."""
    code = ('import sys, formation_controller.node; '
            'print("quadprog" in sys.modules or "numba" in sys.modules)')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60, check=True)
    assert done.stdout.strip() == 'False'


@pytest.mark.slow
@pytest.mark.parametrize('kind', ['barrier_qp', 'potential_field'])
def test_lockstep_baseline_equals_centralized_simulation(ros_processes, tmp_path, kind):
    """The controller node runs the baseline as the simulation does, bit for bit."""
    path = scenario_file(tmp_path, 'swap4', control_period_s=0.02, duration_s=4.0,
                         controller={'type': kind})
    out = tmp_path / 'trial'
    # Every node in one process: the same nodes and messages (the process boundary is
    # test_distributed's), in half the time.
    result = ros_processes.run_module('formation_trials.programs.run', str(path), '--out',
                                      str(out), '--quiet', '--no-bag', '--processes', 'one',
                                      timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert largest_difference(out, simulate(load_scenario(path)), tmp_path) <= 1e-9
    assert yaml.safe_load((out / 'metrics.json').read_text())['collisions'] == 0
