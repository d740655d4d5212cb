"""What the study tests share: a tiny study file on the shipped swap4."""

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SWAP4 = ROOT / 'scenarios' / 'swap4.yaml'


def write_study(directory, name='tiny', **changes):
    """A study of swap4 cut to 1 s at 20 ms, 2 seeds, over the radio loss, with
    ``changes`` replacing top-level keys; returns its path."""
    data = {
        'name': name,
        'scenario': str(SWAP4),
        'scenario_overrides': {'duration_s': 1.0, 'control_period_s': 0.02},
        'seeds': {'first': 0, 'runs_per_cell': 2},
        'draw': {'positions': {'around_initial_m': 0.5},
                 'heading': {'around_initial_rad': 0.2},
                 'physical': {'mc': [28.0, 32.0]}},
        'grid': {'radio_loss': [0.0, 0.2]},
    }
    data.update(changes)
    path = Path(directory) / f'{name}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path
