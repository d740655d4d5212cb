"""The neighbour memory forgets a robot that left the radio range as the paper's law
does: a seeded five-robot ring crossing to the opposite slots, comm radius 5 m (= the
ring's spacing, so b_ij = Rc for neighbours on the ring), lossless radio. With the
default 3 s memory the centralized simulation equals, bit for bit, the same run with
the memory off (a hold shorter than one period), with prediction on and off and in
both realizations; before the range test robots drove into the frozen position of
neighbours that had left (a ghost), and the runs parted at the first separation."""

import math

import numpy as np
import pytest

from formation_lab.scenario import parse_scenario
from formation_lab.simulation import make_radio, simulate

RC = 5.0
SPACING = 5.0
N = 5


def ring_crossing(seed, hold_s, duration_s, prediction=False, at_robot=False, loss=0.0):
    """Five robots on a ring of slots ``SPACING`` apart, each starting near the point
    opposite its slot (its offset reflected through q_od(0)), heading drawn."""
    rng = np.random.default_rng(seed)
    radius = SPACING / (2.0 * math.sin(math.pi / N))
    robots = []
    for k in range(N):
        angle = math.pi / 4 + 2.0 * math.pi * k / N
        offset = (radius * math.cos(angle), radius * math.sin(angle))
        start = (15.0 - offset[0] + rng.uniform(-0.4, 0.4), -offset[1] + rng.uniform(-0.4, 0.4))
        robots.append({
            'id': k + 1, 'offset_m': list(offset),
            'initial_pose': [*start, math.pi / 2 + rng.uniform(-0.3, 0.3)],
            'physical': {'mc': float(rng.uniform(25.0, 35.0)),
                         'Ic': float(rng.uniform(12.5, 18.75))}})
    data = {
        'name': f'ring5_s{seed}', 'duration_s': duration_s, 'control_period_s': 0.01,
        'neighbour_hold_s': hold_s, 'neighbour_prediction': prediction,
        'reference': {'type': 'circle', 'center_m': [0.0, 0.0], 'radius_m': 15.0,
                      'speed_mps': 0.5},
        'controller': {'k0': 0.9, 'k_phi': 1.0, 'L_diag': [20.0, 20.0],
                       'gamma_diag': [2] * 6, 'p': 3},
        'robot_defaults': {
            'safety_radius_m': 1.0, 'comm_radius_m': RC, 'theta_hat0': [0] * 6,
            'physical': {'r': 0.15, 'b': 0.75, 'a': 0.3, 'mc': 30.0, 'mw': 1.0,
                         'Ic': 15.625, 'Iw': 0.005, 'Im': 0.0025, 'd11': 5.0, 'd22': 5.0}},
        'robots': robots}
    if at_robot:
        data['torque_loop'] = {'at': 'robot', 'period_s': 0.001}
    return parse_scenario(data)


def separations(trace):
    """How many times a pair went from within RC to beyond it, period to period."""
    xy = np.stack([trace.x, trace.y], axis=-1)
    d = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
    upper = np.triu_indices(N, 1)
    d = d[:, upper[0], upper[1]]
    return int(np.count_nonzero((d[:-1] <= RC) & (d[1:] > RC)))


def assert_same_run(a, b):
    assert a.diverged == b.diverged
    for name in ('x', 'y', 'yaw', 'v', 'w', 'theta_hat', 'torque', 'applied_torque'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize('seed, prediction, at_robot', [
    (7, False, False),
    pytest.param(8, True, False, marks=pytest.mark.slow),
    pytest.param(9, False, True, marks=pytest.mark.slow),
    pytest.param(10, True, True, marks=pytest.mark.slow),
])
def test_a_ring_crossing_with_the_memory_equals_it_without(seed, prediction, at_robot):
    duration = 30.0
    with_memory = simulate(ring_crossing(seed, 3.0, duration, prediction, at_robot))
    without = simulate(ring_crossing(seed, 0.005, duration, prediction, at_robot))
    assert with_memory.diverged is None
    assert separations(with_memory) >= 2, 'no pair separated through the radio range'
    assert_same_run(with_memory, without)


def test_a_lossy_ring_crossing_still_bridges_lost_messages():
    """At 10 % loss the memory bridges the lost messages of neighbours in range: the
    run stays within centimetres of the lossless one, where the memory-free law,
    whose potentials switch off at every lost message, diverges within 3 s."""
    duration = 10.0
    lossless = simulate(ring_crossing(7, 3.0, duration))

    def lossy(hold_s):
        scenario = ring_crossing(7, hold_s, duration)
        return simulate(scenario, radio=make_radio(scenario, loss_probability=0.1, seed=3))

    bridged, forgetful = lossy(3.0), lossy(0.005)
    assert bridged.diverged is None
    assert np.hypot(bridged.x - lossless.x, bridged.y - lossless.y).max() < 0.05
    assert forgetful.diverged is not None and forgetful.diverged['t_s'] < 3.0
