"""Intervals of rates: the Wilson score interval of a success rate (Wilson 1927; what
statsmodels' ``proportion_confint(method='wilson')`` computes), and its form for a
per-agent rate whose agents are grouped in runs."""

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
    return _wilson(successes / trials, trials, z)


def _wilson(p, n, z):
    """The Wilson score interval of the rate ``p`` observed in ``n`` trials (``n`` may
    be fractional: an effective sample size)."""
    z2 = z * z
    denominator = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    # At 0 and at every success the bound is exactly 0 or 1; the sum above is off by an ulp.
    low = 0.0 if p == 0.0 else max(0.0, centre - half)
    high = 1.0 if p == 1.0 else min(1.0, centre + half)
    return low, high


def clustered_wilson_interval(successes, sizes, z=Z_95):
    """A 95 % interval of a per-agent rate, the agents grouped in runs.

    Agents of one run share its start, its radio and each other's motion, so they are
    not independent trials and the Wilson interval of all agents would be too narrow.
    This is the Wilson interval with the effective sample size of a clustered sample
    (Kish's design effect, as Korn and Graubard 1998 use it for survey proportions):
    ``n_eff = p (1 - p) / var``, ``var`` the between-run (cluster-robust) variance of
    the pooled rate ``p = sum(successes) / sum(sizes)``, held within
    ``[runs, agents]``: no narrower than if the agents were independent and no wider
    than if each run were one trial. Where ``p`` is 0 or 1 the variance says nothing
    about how the agents of a run co-vary, and ``n_eff`` is the number of runs.

    Parameters
    ----------
    successes, sizes : sequence of int
        Per run: the agents that succeeded and the agents in it (``sizes >= 1``).

    Returns
    -------
    tuple of float
        ``(low, high)``.

    Raises
    ------
    ValueError
        Without runs, or with counts outside ``0 <= successes <= sizes``.
    """
    successes = [int(k) for k in successes]
    sizes = [int(m) for m in sizes]
    runs = len(sizes)
    if runs < 1 or len(successes) != runs or not all(
            0 <= k <= m and m >= 1 for k, m in zip(successes, sizes)):
        raise ValueError(f'need runs with 0 <= successes <= sizes, sizes >= 1, got '
                         f'{successes} of {sizes}')
    total, agents = sum(successes), sum(sizes)
    p = total / agents
    if total in (0, agents) or runs == 1:
        n_eff = runs
    else:
        residual = sum((k - p * m) ** 2 for k, m in zip(successes, sizes))
        variance = runs / (runs - 1) * residual / agents ** 2
        n_eff = agents if variance == 0.0 else min(agents, max(runs, p * (1 - p) / variance))
    return _wilson(p, n_eff, z)
