"""The tables of a study: runs sorted whatever order they finished in, one summary row
per cell with its interval, and controllers compared on the same seeds."""

import pandas as pd
import pytest

from formation_studies.intervals import wilson_interval
from formation_studies.summary import paired_comparison, runs_table, summary_table


def row(cell, controller, seed, success, clearance=1.0, converged_at=5.0):
    return {'run_id': f'c{cell}-s{seed}', 'cell': cell, 'label': controller,
            'controller': controller, 'seed': seed, 'draws': 1, 'success': success,
            'collided': False, 'diverged': not success, 'converged': success,
            'min_clearance_m': clearance, 'convergence_time_s': converged_at if success else None,
            'control_effort': 2.0, 'wall_time_s': 0.1}


ROWS = [row(1, 'b', 1, False), row(0, 'a', 1, True, 2.0), row(0, 'a', 0, True, 1.0),
        row(1, 'b', 0, True, 3.0), row(0, 'a', 2, False, 4.0), row(1, 'b', 2, True)]


def test_runs_are_sorted_by_cell_and_seed():
    runs = runs_table(ROWS, ['controller'])
    assert list(zip(runs['cell'], runs['seed'])) == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]
    assert runs_table(list(reversed(ROWS)), ['controller']).equals(runs)


def test_each_cell_has_its_rate_interval_and_spread():
    summary = summary_table(runs_table(ROWS, ['controller']), ['controller'])
    first = summary.iloc[0]
    assert (first['runs'], first['successes'], first['divergences']) == (3, 2, 1)
    assert (first['success_low'], first['success_high']) == pytest.approx(wilson_interval(2, 3))
    assert first['min_clearance_m_median'] == 2.0
    assert (first['min_clearance_m_q25'], first['min_clearance_m_q75']) == (1.5, 3.0)
    assert first['convergence_time_s_n'] == 2


def test_controllers_are_compared_seed_by_seed():
    paired = paired_comparison(runs_table(ROWS, ['controller']), ['controller'])
    assert paired.to_dict('records') == [{'controller_a': 'a', 'controller_b': 'b', 'seeds': 3,
                                          'only_a': 1, 'only_b': 1, 'both': 1}]
    assert paired_comparison(pd.DataFrame(ROWS), []).empty
