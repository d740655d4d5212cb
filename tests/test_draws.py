"""What a seed draws: the same start for the same seed, a different one for another,
and only starts that meet the initial clearance (7)."""

import math
from itertools import combinations

import pytest

from formation_studies.draws import DrawError, draw_start
from formation_studies.study_spec import Draw

ROBOTS = [(1, (2.5, 2.5), (12.5, -2.5, 1.5708)), (2, (-2.5, 2.5), (17.5, -2.5, 1.5708)),
          (3, (-2.5, -2.5), (17.5, 2.5, 1.5708)), (4, (2.5, -2.5), (12.5, 2.5, 1.5708))]
PAIR_A = {(i, j): 2.0 for i, j in combinations(range(1, 5), 2)}
START = (15.0, 0.0)
TIGHT = Draw(positions=('region', ((10.0, 16.0), (-3.0, 3.0))),
             heading=('uniform_rad', (-math.pi, math.pi)),
             physical=(('d11', 4.0, 6.0), ('mc', 25.0, 35.0)))


def gaps(start):
    return [math.dist(a[:2], b[:2]) for a, b in combinations(start.poses, 2)]


def test_the_same_seed_draws_the_same_start_and_another_seed_another():
    first = draw_start(TIGHT, 7, ROBOTS, START, PAIR_A, 1000)
    assert draw_start(TIGHT, 7, ROBOTS, START, PAIR_A, 1000) == first
    assert draw_start(TIGHT, 8, ROBOTS, START, PAIR_A, 1000).poses != first.poses
    assert all(set(p) == {'d11', 'mc'} and 4.0 <= p['d11'] <= 6.0 and 25.0 <= p['mc'] <= 35.0
               for p in first.physical)


def test_every_kept_start_meets_the_initial_clearance_and_some_needed_redraws():
    starts = [draw_start(TIGHT, seed, ROBOTS, START, PAIR_A, 1000) for seed in range(40)]
    assert all(min(gaps(start)) > 2.0 for start in starts)
    assert max(start.draws for start in starts) > 1


def test_a_region_too_small_for_the_robots_is_refused():
    cramped = Draw(positions=('region', ((0.0, 1.0), (0.0, 1.0))))
    with pytest.raises(DrawError, match='initial clearance'):
        draw_start(cramped, 0, ROBOTS, START, PAIR_A, 50)


@pytest.mark.parametrize(('mode', 'centre'), [
    ('around_initial_m', lambda robot: robot[2][:2]),
    ('around_slots_m', lambda robot: (START[0] + robot[1][0], START[1] + robot[1][1])),
    ('around_opposite_slots_m', lambda robot: (START[0] - robot[1][0], START[1] - robot[1][1])),
])
def test_positions_fall_within_the_radius_of_their_centre(mode, centre):
    draw = Draw(positions=(mode, 0.7), heading=('around_initial_rad', 0.3))
    for seed in range(10):
        start = draw_start(draw, seed, ROBOTS, START, PAIR_A, 1000)
        for robot, pose in zip(ROBOTS, start.poses):
            assert math.dist(pose[:2], centre(robot)) <= 0.7
            assert abs(pose[2] - robot[2][2]) <= 0.3


def test_nothing_drawn_keeps_the_base_start():
    start = draw_start(Draw(), 3, ROBOTS, START, PAIR_A, 10)
    assert start.poses == tuple(robot[2] for robot in ROBOTS) and start.draws == 0
