"""Constants of the collision potential beta_ij shared by a pair of robots.

The bump function of eq. (21) is evaluated between ``a_ij`` (where beta_ij becomes
infinite) and ``b_ij`` (beyond which it is exactly zero). The paper needs
``a_ij >= R_i + R_j`` and ``b_ij <= min(Rc_i, Rc_j, |l_i - l_j|)``, and beta_ij = beta_ji
only holds if both robots use the very same two numbers, so they are computed here in
a form that gives identical bits whichever robot of the pair computes them.
"""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PairConstants:
    """The two radii of the collision potential of one pair of robots.

    Attributes
    ----------
    a : float
        a_ij [m]: the distance at which beta_ij is infinite.
    b : float
        b_ij [m]: the distance from which beta_ij and its derivatives vanish.
    """

    a: float
    b: float


def default_pair_constants(R_i, R_j, Rc_i, Rc_j, l_i, l_j):
    """Return the widest constants the paper allows for robots i and j.

    ``a = R_i + R_j`` and ``b = min(Rc_i, Rc_j, |l_i - l_j|)``. The result is bitwise
    the same with i and j exchanged (addition and ``min`` commute, and ``math.hypot``
    depends only on the magnitudes of the offset differences), so two robots that
    compute it separately agree exactly. No validity check is made here: whether
    ``a < b`` is for the caller to decide.

    Parameters
    ----------
    R_i, R_j : float
        Safety radii [m].
    Rc_i, Rc_j : float
        Communication radii [m].
    l_i, l_j : sequence of two floats
        Formation offsets [m].

    Returns
    -------
    PairConstants
        ``a_ij`` and ``b_ij``.
    """
    spacing = math.hypot(l_i[0] - l_j[0], l_i[1] - l_j[1])
    return PairConstants(a=R_i + R_j, b=min(Rc_i, Rc_j, spacing))
