"""Pair constants (pairs): the defaults a_ij = R_i + R_j and b_ij = min(Rc_i, Rc_j,
|l_i - l_j|), the same bit for bit whichever robot of the pair asks."""

import random

from formation_controller.pairs import PairConstants, default_pair_constants


def test_default_pair_constants_are_bitwise_symmetric():
    rng = random.Random(20240601)
    for _ in range(2000):
        R_i, R_j = rng.uniform(0.1, 2.0), rng.uniform(0.1, 2.0)
        Rc_i, Rc_j = R_i + rng.uniform(0.1, 8.0), R_j + rng.uniform(0.1, 8.0)
        l_i = (rng.uniform(-20, 20), rng.uniform(-20, 20))
        l_j = (rng.uniform(-20, 20), rng.uniform(-20, 20))
        ij = default_pair_constants(R_i, R_j, Rc_i, Rc_j, l_i, l_j)
        ji = default_pair_constants(R_j, R_i, Rc_j, Rc_i, l_j, l_i)
        assert (ij.a.hex(), ij.b.hex()) == (ji.a.hex(), ji.b.hex())
    assert (default_pair_constants(1.0, 1.0, 6.0, 6.0, (2.5, 2.5), (-2.5, 2.5))
            == PairConstants(2.0, 5.0))
    far = default_pair_constants(1.0, 0.5, 6.0, 3.0, (0.0, 0.0), (30.0, 40.0))
    assert far == PairConstants(1.5, 3.0)
