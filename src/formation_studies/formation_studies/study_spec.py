"""Study files: one base scenario, what a seed draws, and a grid of factors.

A study is loaded once, refused with a :class:`StudyError` (one line that starts
with the file's path) if it is malformed, and then handed around as frozen
dataclasses. Every cell's scenario is built and validated when the study is
loaded (:func:`formation_studies.tasks.check_cells`), so a study never starts a run
it cannot finish for a reason the file could have told.

The file form (YAML; units in the key names; paths relative to the study file)::

    name: baseline_comparison
    scenario: ../scenarios/swap4.yaml
    scenario_overrides: {duration_s: 60.0}   # optional, merged into the base key by key
    seeds:
      first: 0                  # optional, default 0
      runs_per_cell: 30         # seeds first, first + 1, ... in every cell
      max_draws: 1000           # optional: draws per seed before the study is refused
    draw:                       # optional: what a seed draws; absent = the base start
      positions: {around_initial_m: 1.0}   # or {around_slots_m: r}, {around_opposite_slots_m: r},
                                           # or {region: {x_m: [lo, hi], y_m: [lo, hi]}}
      heading: {around_initial_rad: 0.3}   # or {uniform_rad: [lo, hi]}; optional
      physical: {mc: [27.0, 33.0], d11: [4.0, 6.0]}   # optional: uniform, per robot
    formation: {shape: ring, spacing_m: 5.0}   # needed with grid.robots: ring, line, grid
    grid:                       # optional; each a list of values, a factor absent = the base's
      controller: [do_backstepping, barrier_qp, potential_field]   # types, or whole blocks;
                                # a block's torque_loop ({at: robot, period_s: 0.001}) is
                                # that controller's realization, for its cells only
      comm_radius_m: [4.0, 6.0, 8.0]
      radio_loss: [0.0, 0.1]
      radio_delay_s: [0.0]
      control_period_s: [0.01]
      torque_loop: [controller, robot]
      robots: [4, 5]
    success: {final_position_error_m: 0.1}    # optional, this default
    figures: {phase: [comm_radius_m, radio_loss]}   # optional: the phase diagram's axes

Drawn starts are kept only when they meet the paper's initial clearance (7) for the
cell's pair constants; a seed draws the same start in every cell of the same
formation (:mod:`formation_studies.draws`).
"""

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

from formation_common.bounded_yaml import YamlError, read_yaml_file
from formation_controller.config_fields import (
    ScenarioError, check_keys, describe, expect_integer, expect_mapping, expect_number,
    expect_numbers)
from formation_controller.realization import TORQUE_LOOP_SITES


class StudyError(ValueError):
    """A study file that is malformed or whose cells cannot be run."""


#: Grid factors in the order cells are enumerated (the last varies fastest).
FACTORS = ('controller', 'robots', 'comm_radius_m', 'radio_loss', 'radio_delay_s',
           'control_period_s', 'torque_loop')
#: Shapes a formation of ``robots`` slots can be generated in.
SHAPES = ('ring', 'line', 'grid')
POSITION_MODES = ('around_initial_m', 'around_slots_m', 'around_opposite_slots_m', 'region')
HEADING_MODES = ('around_initial_rad', 'uniform_rad')
#: A run succeeds when its final position error is below this [m] (issue 14).
SUCCESS_ERROR_M = 0.1
#: Runs a study may hold, so a typing slip does not queue a year of work.
MAX_RUNS = 1_000_000
_TOP_REQUIRED = ('name', 'scenario', 'seeds')
_TOP_OPTIONAL = ('scenario_overrides', 'draw', 'formation', 'grid', 'success', 'figures')
_SEEDS_REQUIRED = ('runs_per_cell',)
_SEEDS_OPTIONAL = ('first', 'max_draws')
_DRAW_KEYS = ('positions', 'heading', 'physical')
_PHYSICAL_KEYS = ('r', 'b', 'a', 'mc', 'mw', 'Ic', 'Iw', 'Im', 'd11', 'd22')
_MAX_ROBOTS = 200


@dataclass(frozen=True)
class Draw:
    """What a seed draws.

    Attributes
    ----------
    positions : tuple or None
        ``(mode, value)``: ``around_initial_m``, ``around_slots_m`` or
        ``around_opposite_slots_m`` with a radius [m] (uniform in the disc), or
        ``region`` with ``((x_lo, x_hi), (y_lo, y_hi))`` [m]; None keeps the base's.
    heading : tuple or None
        ``('around_initial_rad', half_width)`` or ``('uniform_rad', (lo, hi))``.
    physical : tuple
        ``((key, lo, hi), ...)`` of the physical parameters drawn per robot, sorted.
    """

    positions: tuple | None = None
    heading: tuple | None = None
    physical: tuple = ()


@dataclass(frozen=True)
class Study:
    """A validated study file.

    Attributes
    ----------
    name : str
    path : pathlib.Path
        The study file.
    scenario_path : pathlib.Path
        The base scenario file.
    base : dict
        The base scenario's data with ``scenario_overrides`` merged in.
    first_seed, runs_per_cell, max_draws : int
    draw : Draw
    formation : tuple or None
        ``(shape, spacing_m)``.
    grid : tuple
        ``((factor, (value, ...)), ...)`` in :data:`FACTORS` order, only those given.
    success_error_m : float
    phase : tuple or None
        Two factors for the phase diagram.
    sha256 : str
        Hash of the study file and the base scenario file together.
    """

    name: str
    path: Path
    scenario_path: Path
    base: dict
    first_seed: int
    runs_per_cell: int
    max_draws: int
    draw: Draw
    formation: tuple | None
    grid: tuple
    success_error_m: float
    phase: tuple | None
    sha256: str

    @property
    def seeds(self):
        """range: The seeds of every cell."""
        return range(self.first_seed, self.first_seed + self.runs_per_cell)

    def factor_values(self, factor):
        """The values of ``factor`` in the grid, or None when it is not a factor."""
        return dict(self.grid).get(factor)


def load_study(path):
    """Read and validate a study file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        If the study or its base scenario cannot be read or is malformed.
    """
    path = Path(path)
    try:
        data = read_yaml_file(path)
        return _parse(data, path)
    except (YamlError, ScenarioError, StudyError) as err:
        text = str(err)
        raise StudyError(text if text.startswith(str(path)) else f'{path}: {text}') from None


def study_hash(path, scenario_path):
    """SHA-256 of the study file's bytes followed by the base scenario's."""
    digest = hashlib.sha256()
    for item in (path, scenario_path):
        digest.update(Path(item).read_bytes())
    return digest.hexdigest()


def _parse(data, path):
    top = expect_mapping(data, 'top level')
    check_keys(top, 'top level', _TOP_REQUIRED, _TOP_OPTIONAL)
    name = top['name']
    if not isinstance(name, str) or not name or '/' in name:
        raise StudyError(f'name: must be a non-empty string without "/", got {describe(name)}')
    if not isinstance(top['scenario'], str):
        raise StudyError(f'scenario: must be a path, got {describe(top["scenario"])}')
    scenario_path = (path.parent / top['scenario']).resolve()
    try:
        base = read_yaml_file(scenario_path)
    except YamlError as err:
        raise StudyError(f'scenario: {err}') from None
    expect_mapping(base, f'scenario {scenario_path}')
    if 'scenario_overrides' in top:
        base = merge(base, expect_mapping(top['scenario_overrides'], 'scenario_overrides'))
    seeds = expect_mapping(top['seeds'], 'seeds')
    check_keys(seeds, 'seeds', _SEEDS_REQUIRED, _SEEDS_OPTIONAL)
    first = expect_integer(seeds.get('first', 0), 'seeds.first')
    if first < 0:
        raise StudyError(f'seeds.first: must be at least 0, got {first}')
    runs = _positive_integer(seeds['runs_per_cell'], 'seeds.runs_per_cell')
    max_draws = _positive_integer(seeds.get('max_draws', 1000), 'seeds.max_draws')
    draw = _draw(top.get('draw', {}))
    formation = _formation(top['formation']) if 'formation' in top else None
    grid = _grid(top.get('grid', {}))
    grid_factors = dict(grid)
    if 'robots' in grid_factors:
        if formation is None:
            raise StudyError('grid.robots: needs a formation block (shape and spacing_m) to '
                             'place the slots of each number of robots')
        if draw.positions is None or draw.positions[0] == 'around_initial_m':
            raise StudyError('grid.robots: the base scenario\'s initial poses fit only its own '
                             'robots; draw.positions must be around_slots_m, '
                             'around_opposite_slots_m or region')
    cells = math.prod(len(values) for _, values in grid)
    if cells * runs > MAX_RUNS:
        raise StudyError(f'{cells} cells x {runs} runs is more than the {MAX_RUNS} runs a study '
                         'may hold')
    success = expect_mapping(top.get('success', {}), 'success')
    check_keys(success, 'success', (), ('final_position_error_m',))
    error = expect_number(success.get('final_position_error_m', SUCCESS_ERROR_M),
                          'success.final_position_error_m', positive=True)
    phase = _phase(top.get('figures', {}), grid_factors)
    return Study(name=name, path=path.resolve(), scenario_path=scenario_path, base=base,
                 first_seed=first, runs_per_cell=runs, max_draws=max_draws, draw=draw,
                 formation=formation, grid=grid, success_error_m=error, phase=phase,
                 sha256=study_hash(path, scenario_path))


def merge(base, overrides):
    """``base`` with ``overrides`` merged in: mappings key by key, anything else replaced."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def _positive_integer(value, where):
    number = expect_integer(value, where)
    if number < 1:
        raise StudyError(f'{where}: must be at least 1, got {number}')
    return number


def _range(value, where, *, lowest=None):
    lo, hi = expect_numbers(value, where, 2)
    if not lo <= hi:
        raise StudyError(f'{where}: the low end {lo:g} is above the high end {hi:g}')
    if lowest is not None and lo < lowest:
        raise StudyError(f'{where}: must not go below {lowest:g}, got {lo:g}')
    return lo, hi


def _one_mode(block, where, modes):
    block = expect_mapping(block, where)
    check_keys(block, where, (), modes)
    if len(block) != 1:
        raise StudyError(f'{where}: give exactly one of {", ".join(modes)}')
    return next(iter(block.items()))


def _draw(value):
    block = expect_mapping(value, 'draw')
    check_keys(block, 'draw', (), _DRAW_KEYS)
    positions = heading = None
    if 'positions' in block:
        mode, item = _one_mode(block['positions'], 'draw.positions', POSITION_MODES)
        where = f'draw.positions.{mode}'
        if mode == 'region':
            region = expect_mapping(item, where)
            check_keys(region, where, ('x_m', 'y_m'))
            positions = (mode, (_range(region['x_m'], f'{where}.x_m'),
                                _range(region['y_m'], f'{where}.y_m')))
        else:
            positions = (mode, expect_number(item, where, positive=True))
    if 'heading' in block:
        mode, item = _one_mode(block['heading'], 'draw.heading', HEADING_MODES)
        where = f'draw.heading.{mode}'
        heading = (mode, _range(item, where) if mode == 'uniform_rad'
                   else expect_number(item, where, positive=True))
    physical = []
    if 'physical' in block:
        params = expect_mapping(block['physical'], 'draw.physical')
        check_keys(params, 'draw.physical', (), _PHYSICAL_KEYS)
        for key in sorted(params):
            lo, hi = _range(params[key], f'draw.physical.{key}', lowest=0.0)
            physical.append((key, lo, hi))
    return Draw(positions=positions, heading=heading, physical=tuple(physical))


def _formation(value):
    block = expect_mapping(value, 'formation')
    check_keys(block, 'formation', ('shape', 'spacing_m'))
    if block['shape'] not in SHAPES:
        raise StudyError(f'formation.shape: must be one of {", ".join(SHAPES)}, got '
                         f'{describe(block["shape"])}')
    return block['shape'], expect_number(block['spacing_m'], 'formation.spacing_m', positive=True)


def _grid(value):
    block = expect_mapping(value, 'grid')
    check_keys(block, 'grid', (), FACTORS)
    out = []
    for factor in FACTORS:
        if factor not in block:
            continue
        values = block[factor]
        where = f'grid.{factor}'
        if not isinstance(values, list) or not values:
            raise StudyError(f'{where}: must be a non-empty list of values, got {describe(values)}')
        parsed = tuple(_factor_value(factor, item, f'{where}[{k}]') for k, item in enumerate(values))
        # Controllers are told apart by their type in the tables and figures.
        keys = [controller_name(item) if factor == 'controller' else item for item in parsed]
        if len(set(keys)) != len(keys):
            raise StudyError(f'{where}: lists a value twice (controllers: a type at most once)')
        out.append((factor, parsed))
    return tuple(out)


def _factor_value(factor, item, where):
    if factor == 'controller':
        if isinstance(item, str):
            return item
        block = expect_mapping(item, where)
        if not isinstance(block.get('type'), str):
            raise StudyError(f'{where}: a controller block needs its type, got {describe(item)}')
        return dict(block)
    if factor == 'robots':
        number = _positive_integer(item, where)
        if number > _MAX_ROBOTS:
            raise StudyError(f'{where}: at most {_MAX_ROBOTS} robots, got {number}')
        return number
    if factor == 'torque_loop':
        if item not in TORQUE_LOOP_SITES:
            raise StudyError(f'{where}: must be one of {", ".join(TORQUE_LOOP_SITES)}, got '
                             f'{describe(item)}')
        return item
    if factor == 'radio_loss':
        loss = expect_number(item, where)
        if not 0.0 <= loss < 1.0:
            raise StudyError(f'{where}: a loss probability is in [0, 1), got {loss:g}')
        return loss
    if factor == 'radio_delay_s':
        delay = expect_number(item, where)
        if delay < 0.0:
            raise StudyError(f'{where}: must be at least 0, got {delay:g}')
        return delay
    return expect_number(item, where, positive=True)


def _phase(value, grid_factors):
    block = expect_mapping(value, 'figures')
    check_keys(block, 'figures', (), ('phase',))
    if 'phase' not in block:
        varied = [factor for factor in FACTORS
                  if len(grid_factors.get(factor, ())) > 1 and factor != 'controller']
        return tuple(varied[:2]) if len(varied) >= 2 else None
    axes = block['phase']
    if not isinstance(axes, list) or len(axes) != 2 or axes[0] == axes[1]:
        raise StudyError(f'figures.phase: must name two different grid factors, got {describe(axes)}')
    for axis in axes:
        if axis not in grid_factors:
            raise StudyError(f'figures.phase: {axis!r} is not a factor of the grid '
                             f'(grid: {", ".join(grid_factors) or "none"})')
    return tuple(axes)


def cell_label(factors):
    """Short text naming a cell by its factor values, e.g. ``barrier_qp rc=4 loss=0.1``."""
    short = {'robots': 'n', 'comm_radius_m': 'rc', 'radio_loss': 'loss',
             'radio_delay_s': 'delay', 'control_period_s': 'dt', 'torque_loop': 'loop'}
    parts = []
    for factor, value in factors.items():
        if factor == 'controller':
            parts.append(controller_name(value))
        else:
            parts.append(f'{short[factor]}={value:g}' if isinstance(value, (int, float))
                         else f'{short[factor]}={value}')
    return ' '.join(parts) or 'base'


def controller_name(value):
    """The name of a controller factor value (a type, or a block's type)."""
    return value if isinstance(value, str) else value['type']
