"""The Wilson score interval against values statsmodels' proportion_confint(...,
method='wilson') gives (statsmodels 0.14: 8 of 10 is (0.4901624715, 0.9433178485))."""

import pytest

from formation_studies.intervals import wilson_interval


@pytest.mark.parametrize(('successes', 'trials', 'low', 'high'), [
    (8, 10, 0.4901624715, 0.9433178485),
    (5, 10, 0.2365930905, 0.7634069095),
    (0, 10, 0.0, 0.2775327999),
    (10, 10, 0.7224672001, 1.0),
    (1, 30, 0.0059085904, 0.1667039099),
    (27, 30, 0.7437891742, 0.9654001113),
])
def test_known_values(successes, trials, low, high):
    assert wilson_interval(successes, trials) == pytest.approx((low, high), abs=1e-9)


def test_the_ends_are_exact_and_the_interval_holds_the_rate():
    assert wilson_interval(0, 30)[0] == 0.0
    assert wilson_interval(30, 30)[1] == 1.0
    for k in range(31):
        low, high = wilson_interval(k, 30)
        assert 0.0 <= low <= k / 30 <= high <= 1.0


@pytest.mark.parametrize(('successes', 'trials'), [(-1, 10), (11, 10), (0, 0)])
def test_impossible_counts_are_refused(successes, trials):
    with pytest.raises(ValueError, match='successes <= trials'):
        wilson_interval(successes, trials)
