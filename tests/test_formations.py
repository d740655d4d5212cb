"""Formation offsets from a shape and a spacing."""

import math
from itertools import combinations

import pytest

from formation_studies.formations import formation_offsets


@pytest.mark.parametrize('shape', ['ring', 'line', 'grid'])
@pytest.mark.parametrize('count', [1, 2, 4, 5, 9])
def test_slots_are_centred_and_at_least_the_spacing_apart(shape, count):
    offsets = formation_offsets(shape, 5.0, count)
    assert len(offsets) == count
    if shape != 'grid' or count in (1, 4, 9):
        assert sum(x for x, _ in offsets) == pytest.approx(0.0, abs=1e-9)
        assert sum(y for _, y in offsets) == pytest.approx(0.0, abs=1e-9)
    gaps = [math.dist(a, b) for a, b in combinations(offsets, 2)]
    assert all(gap >= 5.0 - 1e-9 for gap in gaps)
    if count > 1:
        assert min(gaps) == pytest.approx(5.0)


def test_the_ring_of_four_is_the_shipped_square():
    got = [(round(x, 9), round(y, 9)) for x, y in formation_offsets('ring', 5.0, 4)]
    assert got == [(2.5, 2.5), (-2.5, 2.5), (-2.5, -2.5), (2.5, -2.5)]


def test_an_unknown_shape_is_refused():
    with pytest.raises(ValueError, match='star'):
        formation_offsets('star', 5.0, 3)
