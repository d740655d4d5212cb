"""PeriodLateness: what a node says of its own periodic work on its status."""

import pytest

from formation_common.health import LATENESS_KEY, PeriodLateness


def test_the_achieved_rate_and_the_largest_lateness_are_reported():
    late = PeriodLateness(0.02, 'law')
    assert dict(late.report(0.0))['law rate [Hz]'] == 'not run yet'
    t = 10.0
    for _ in range(25):
        late.ran(t)
        t += 0.02
    late.ran(t + 0.1)        # one run 0.1 s late
    values = dict(late.report(t + 0.1))
    assert float(values['law rate [Hz]']) == pytest.approx(26 / 0.6, rel=1e-3)
    assert values['law nominal rate [Hz]'] == '50'
    assert float(values[f'law {LATENESS_KEY}']) == pytest.approx(0.1, abs=1e-3)
    # A new window; the largest lateness stays the trial's.
    late.ran(t + 0.12)
    values = dict(late.report(t + 0.2))
    assert float(values['law rate [Hz]']) == pytest.approx(1 / 0.1, rel=1e-3)
    assert float(values[f'law {LATENESS_KEY}']) == pytest.approx(0.1, abs=1e-3)
