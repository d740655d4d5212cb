"""The Wilson score interval of a success rate (Wilson 1927; what statsmodels'
``proportion_confint(method='wilson')`` computes)."""

import math

#: The two-sided 95 % normal quantile, Phi^-1(0.975).
Z_95 = 1.959963984540054


def wilson_interval(successes, trials, z=Z_95):
    """Wilson score interval of ``successes`` out of ``trials``.

    Unlike the normal (Wald) interval it stays inside [0, 1] and is not empty at 0
    or ``trials`` successes, which is where a good controller's rate lives.

    Parameters
    ----------
    successes, trials : int
        ``0 <= successes <= trials``, ``trials >= 1``.
    z : float
        Normal quantile of the confidence level (default 95 %, two-sided).

    Returns
    -------
    tuple of float
        ``(low, high)``.

    Raises
    ------
    ValueError
        If the counts are not as above.
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f'need 0 <= successes <= trials and trials >= 1, got '
                         f'{successes} of {trials}')
    p = successes / trials
    z2 = z * z
    denominator = 1.0 + z2 / trials
    centre = (p + z2 / (2.0 * trials)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / trials + z2 / (4.0 * trials * trials))
    # At 0 and at every success the bound is exactly 0 or 1; the sum above is off by an ulp.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high
