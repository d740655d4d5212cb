"""The range relay's link model: the grid-indexed neighbour sets equal the brute-force
application of ``hears``, and the link decisions built on them."""

import math
import random

import pytest

from formation_network.radio import RadioError, RadioLinks, hears, heard_sets, link_lost


def brute_force(positions, radius):
    return {i: [j for j in sorted(positions) if j != i and hears(positions[i], positions[j], radius[i])]
            for i in sorted(positions)}


def formation(n, spacing, jitter, rng, origin=(0.0, 0.0)):
    cols = math.ceil(math.sqrt(n))
    return {rid: (origin[0] + spacing * (rid % cols) + rng.uniform(-jitter, jitter),
                  origin[1] + spacing * (rid // cols) + rng.uniform(-jitter, jitter))
            for rid in range(1, n + 1)}


@pytest.mark.parametrize('seed', range(20))
def test_grid_equals_brute_force_on_random_layouts(seed):
    """Formations of constant density, uniform clouds dense and sparse, radii that
    differ per robot, coordinates far from the origin and negative."""
    rng = random.Random(seed)
    n = rng.choice([2, 3, 7, 30, 120])
    kind = seed % 3
    if kind == 0:
        positions = formation(n, rng.uniform(1.0, 8.0), rng.uniform(0.0, 3.0), rng,
                              origin=(rng.uniform(-1e4, 1e4), rng.uniform(-1e4, 1e4)))
    else:
        side = rng.uniform(1.0, 200.0)
        positions = {rid: (rng.uniform(-side, side), rng.uniform(-side, side)) for rid in range(n)}
    radius = {rid: rng.choice([1.0, 2.5, 6.0, rng.uniform(0.5, 30.0)]) for rid in positions}
    assert heard_sets(positions, radius) == brute_force(positions, radius)


def test_robots_exactly_at_the_radius_and_one_ulp_either_side():
    """The screen is decided by ``hears`` itself near the radius: exactly at it is
    heard (``<=``), one ulp beyond is not, whatever numpy's rounding."""
    rng = random.Random(7)
    positions = {0: (0.0, 0.0)}
    rid = 1
    for r in (5.0, 6.0, 1.0 / 3.0, 7.3):
        for dx, dy in ((r, 0.0), (0.0, -r), (-r, 0.0)):
            positions[rid] = (dx, dy)
            rid += 1
    positions[rid] = (3.0, 4.0)   # distance exactly 5
    rid += 1
    for _ in range(200):   # on the circle of radius 6 up to rounding, and one ulp off it
        angle = rng.uniform(0.0, 2.0 * math.pi)
        x, y = 6.0 * math.cos(angle), 6.0 * math.sin(angle)
        for ux, uy in ((x, y), (math.nextafter(x, math.inf), y), (x, math.nextafter(y, -math.inf))):
            positions[rid] = (ux, uy)
            rid += 1
    for r in (5.0, 6.0, 1.0 / 3.0, 7.3):
        radius = {j: r for j in positions}
        expected = brute_force(positions, radius)
        assert heard_sets(positions, radius) == expected
        at_radius = [j for j, (x, y) in positions.items() if j and math.hypot(x, y) == r]
        assert at_radius and set(at_radius) <= set(expected[0])
    beyond = {0: (0.0, 0.0), 1: (math.nextafter(6.0, math.inf), 0.0)}
    assert heard_sets(beyond, {0: 6.0, 1: 6.0}) == {0: [], 1: []}


def test_receivers_radius_decides_and_nobody_hears_itself():
    positions = {1: (0.0, 0.0), 2: (4.0, 0.0), 3: (0.0, 0.0)}
    radius = {1: 3.0, 2: 5.0, 3: 4.0}
    assert heard_sets(positions, radius) == {1: [3], 2: [1, 3], 3: [1, 2]}
    assert heard_sets({}, radius) == {}
    assert heard_sets({1: (1.0, 2.0)}, radius) == {1: []}


def test_lockstep_decisions_match_the_rule_and_the_seeded_draws():
    """Every delivered link is in range and not lost by its own (seed, link, period)
    draw, and every such link is delivered, after its delay."""
    rng = random.Random(3)
    positions = formation(40, 4.0, 1.5, rng)
    radius = {rid: rng.choice([5.0, 6.0, 7.0]) for rid in positions}
    links = RadioLinks(radius, delay_s=0.0, loss_probability=0.3, seed=11,
                       overrides={(2, 1): (0.05, 0.0)}, period=0.01)
    assert links.max_delay_periods == 5
    for k in range(3):
        links.decide(k, positions)
    for i in positions:
        for k in range(3):
            expected = sorted(
                (j, k) for j in positions if j != i and (j, i) != (2, 1)
                and hears(positions[i], positions[j], radius[i])
                and not link_lost(11, j, i, k, 0.3))
            assert links.deliveries(i, k) == expected
    heard_by_1 = hears(positions[1], positions[2], radius[1])
    assert links.deliveries(1, 5) == ([(2, 0)] if heard_by_1 else [])
    links.forget_before(3)
    assert all(links.deliveries(i, k) == [] for i in positions for k in range(3))
    assert links.deliveries(1, 5) == ([(2, 0)] if heard_by_1 else [])


def test_realtime_links_skip_robots_without_a_position():
    radius = {1: 5.0, 2: 5.0, 3: 5.0}
    links = RadioLinks(radius)
    assert links.heard_now({1: (0.0, 0.0), 2: (3.0, 4.0)}) == {1: [2], 2: [1], 3: []}
    assert RadioLinks(radius, loss_probability=1.0).heard_now(
        {1: (0.0, 0.0), 2: (1.0, 0.0), 3: (2.0, 0.0)}) == {1: [], 2: [], 3: []}


@pytest.mark.parametrize('kwargs', [
    {'overrides': {(1, 1): (0.0, 0.0)}}, {'overrides': {(1, 9): (0.0, 0.0)}},
    {'delay_s': -0.1}, {'loss_probability': 1.5}, {'overrides': {(1, 2): (math.nan, 0.0)}}])
def test_bad_link_parameters_are_refused(kwargs):
    with pytest.raises(RadioError):
        RadioLinks({1: 5.0, 2: 5.0}, **kwargs)
