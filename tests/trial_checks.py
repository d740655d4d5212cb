"""Helpers shared by the tests that run trials: scenario variants and the comparison
of a trial's samples with the centralized simulation."""

from pathlib import Path

import numpy as np
import yaml

from formation_trials.outputs import read_samples_csv, write_samples_csv

ROOT = Path(__file__).resolve().parents[1]


def scenario_file(directory, name, **changes):
    """Write ``scenarios/<name>.yaml`` with the keys ``changes`` replaced into
    ``directory`` and return its path."""
    data = yaml.safe_load((ROOT / 'scenarios' / f'{name}.yaml').read_text())
    data.update(changes)
    path = Path(directory) / f'{name}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def largest_difference(out, central, tmp_path):
    """Largest position difference [m] between the samples of the trial in ``out`` and
    the Trace ``central``, over every robot and sample (the sample counts must agree)."""
    central_dir = tmp_path / 'central'
    central_dir.mkdir()
    write_samples_csv(central, central_dir / 'samples.csv')
    trial = read_samples_csv(out / 'samples.csv')
    reference = read_samples_csv(central_dir / 'samples.csv')
    assert sorted(trial) == sorted(reference)
    worst = 0.0
    for rid in reference:
        assert len(trial[rid]['t']) == len(reference[rid]['t'])
        worst = max(worst, np.max(np.hypot(trial[rid]['x'] - reference[rid]['x'],
                                           trial[rid]['y'] - reference[rid]['y'])))
    return worst
