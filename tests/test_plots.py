"""The six figures of a trial (plots.write_plots), of a hand-made Trace
(trial_checks.make_trace) and of one robot alone without phi_II."""

import numpy as np
import pytest

from formation_trials.plots import write_plots
from trial_checks import PERIODS, make_trace, single_robot


@pytest.mark.parametrize('variant', ['three robots', 'one robot, no phi_II'])
def test_write_plots_writes_six_pngs(tmp_path, variant):
    trace = make_trace()
    if variant != 'three robots':
        trace = single_robot(make_trace(lyapunov=np.full(PERIODS, np.nan), lyapunov_applies=False))
    written = write_plots(trace, tmp_path)
    assert [path.name for path in written] == ['paths.png', 'errors.png', 'clearance.png',
                                               'lyapunov.png', 'parameters.png', 'torques.png']
    for path in written:
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', path.name
