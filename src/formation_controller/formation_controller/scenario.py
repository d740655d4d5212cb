"""Scenario files: one trial of the formation controller, validated against the paper.

A scenario names the common reference trajectory, the controller gains, every robot
(formation offset l_i, initial pose, radii, physical parameters, initial parameter
estimates, optional torque limit) and the pair constants of the collision potential.
It is loaded once, refused with a :class:`ScenarioError` if it is malformed or breaks
an assumption the paper's stability and safety proof rests on, and then handed around
as frozen dataclasses, so a running trial never meets an invalid configuration.

The file form (YAML; units in the key names)::

    name: swap4
    duration_s: 150.0
    control_period_s: 0.01
    sample_period_s: 0.1          # optional, default 0.1
    integration_step_s: 0.001     # optional, default 0.001 (largest RK4 substep)
    neighbour_hold_s: 3.0         # optional, default 3.0 (memory of a silent neighbour)
    torque_loop: {at: controller, period_s: 0.001}   # optional, this default
    neighbour_prediction: false   # optional, this default
    reference: {type: circle, center_m: [0.0, 0.0], radius_m: 15.0, speed_mps: 0.5}
    controller: {k0: 0.9, k_phi: 1.0, L_diag: [20.0, 20.0],
                 gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
    divergence: {max_speed_mps: 20.0, max_yaw_rate_radps: 60.0}   # optional
    robot_defaults:               # optional; every key may be set per robot instead
      safety_radius_m: 1.0
      comm_radius_m: 6.0
      physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625,
                 Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
      theta_hat0: [0, 0, 0, 0, 0, 0]
      torque_limit_nm: null       # optional, per wheel; null = unbounded
    robots:
      - {id: 1, offset_m: [2.5, 2.5], initial_pose: [12.5, -2.5, 1.5708]}
      - {id: 2, offset_m: [-2.5, 2.5], initial_pose: [17.5, -2.5, 1.5708],
         physical: {d22: 3.0}}   # merges into robot_defaults.physical key by key
    pairs:                        # optional; a_m and b_m each default as below
      - {ids: [1, 2], a_m: 2.0, b_m: 4.0}

Pair constants default to ``a_ij = R_i + R_j`` and ``b_ij = min(Rc_i, Rc_j,
|l_i - l_j|)`` (see :mod:`formation_controller.pairs`).

``torque_loop`` says where the torque law (38) runs: ``at: controller`` (default)
once per control period, the physics holding the torques (the single-rate law);
``at: robot`` beside the robot every ``period_s`` on its own state (which needs
``control_period_s`` a whole number of ``period_s``, and ``period_s`` no longer than
``integration_step_s``: one RK4 substep per loop step). ``neighbour_prediction``
advances neighbours from their stamp to the instant of use. See
:mod:`formation_controller.realization`.
"""

import copy
from dataclasses import dataclass, field
from collections.abc import Mapping
from types import MappingProxyType

import yaml
from reference_generator.trajectories import Trajectory, TrajectoryError, from_config
from robot_sim_node.physics import PhysicalParams, PhysicsError, substeps_for

from formation_controller.assumptions import (
    check_initial_clearance, check_k0, check_offset_spacing, check_pair)
from formation_controller.config_fields import (
    ScenarioError, check_keys, describe, expect_integer, expect_mapping, expect_number,
    expect_numbers, quote_names)
from formation_controller.law import ControllerGains
from formation_controller.pairs import PairConstants, default_pair_constants
from formation_controller.realization import TorqueLoop, parse_prediction, parse_torque_loop

_TOP_REQUIRED = ('name', 'duration_s', 'control_period_s', 'reference', 'controller', 'robots')
_TOP_OPTIONAL = ('sample_period_s', 'integration_step_s', 'neighbour_hold_s', 'divergence',
                 'robot_defaults', 'pairs', 'torque_loop', 'neighbour_prediction')
_CONTROLLER_KEYS = ('k0', 'k_phi', 'L_diag', 'gamma_diag', 'p')
_DIVERGENCE_KEYS = ('max_speed_mps', 'max_yaw_rate_radps')
_ROBOT_OWN_KEYS = ('id', 'offset_m', 'initial_pose')
_ROBOT_SHARED_KEYS = ('safety_radius_m', 'comm_radius_m', 'physical', 'theta_hat0', 'torque_limit_nm')
_ROBOT_SHARED_REQUIRED = ('safety_radius_m', 'comm_radius_m', 'physical', 'theta_hat0')
_PHYSICAL_KEYS = ('r', 'b', 'a', 'mc', 'mw', 'Ic', 'Iw', 'Im', 'd11', 'd22')
_PAIR_OPTIONAL = ('a_m', 'b_m')
_THETA_SIZE = 6
# Bump functions smoother than C^3 are needed: alpha_w_dot differentiates beta'''.
_MIN_BUMP_ORDER = 3
# Relative slack when asking whether one period is a whole number of another: the
# ratio of two decimal floats such as 150 / 0.01 is off by a few ulps.
_WHOLE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class RobotSpec:
    """One robot of a scenario.

    Attributes
    ----------
    id : int
        Robot id, unique in the scenario and non-negative (it names ROS namespaces).
    offset : tuple of float
        Formation offset l_i [m]: the robot's slot is q_od + l_i.
    initial_pose : tuple of float
        (x [m], y [m], yaw [rad]) of P0 at t = 0.
    safety_radius : float
        R_i [m].
    comm_radius : float
        Rc_i [m], strictly larger than R_i.
    physical : PhysicalParams
        True wheel-level parameters, for the physics only (the controller does not
        know the mass, inertia and damping terms).
    theta_hat0 : tuple of float
        Initial estimate of Theta (36), six entries.
    torque_limit : float or None
        Per-wheel torque limit [N m]; None leaves the torque unbounded, as in the paper.
    """

    id: int
    offset: tuple[float, float]
    initial_pose: tuple[float, float, float]
    safety_radius: float
    comm_radius: float
    physical: PhysicalParams
    theta_hat0: tuple[float, ...]
    torque_limit: float | None = None


@dataclass(frozen=True)
class DivergenceLimits:
    """Speeds beyond which a simulation declares a robot diverged and stops.

    Attributes
    ----------
    max_speed_mps : float
        Largest believable |v| [m/s].
    max_yaw_rate_radps : float
        Largest believable |w| [rad/s].
    """

    max_speed_mps: float = 20.0
    max_yaw_rate_radps: float = 60.0


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated trial.

    Making one refuses a duration or sample period that is not a whole number of
    control periods; every other check is made by :func:`parse_scenario`.

    Attributes
    ----------
    name : str
        Name of the trial.
    duration_s : float
        Length of the trial [s].
    control_period_s : float
        Controller sample period [s]; the torque is held in between.
    sample_period_s : float
        Period of the recorded samples [s].
    integration_step_s : float
        Largest RK4 substep of the physics [s].
    neighbour_hold_s : float
        How long a robot remembers a neighbour it no longer hears [s]
        (:mod:`formation_controller.neighbours`).
    reference : Trajectory
        The common reference q_od(t).
    reference_config : Mapping
        The ``reference`` block as written, to pass on in parameter files.
    controller : ControllerGains
        Gains of the law.
    robots : tuple of RobotSpec
        Robots in ascending id order.
    pairs : Mapping
        ``(i, j) -> PairConstants`` for every unordered pair, ``i < j``.
    divergence : DivergenceLimits
        When a simulation gives up.
    torque_loop : formation_controller.realization.TorqueLoop
        Where the torque law runs.
    neighbour_prediction : bool
        Whether neighbours are predicted to the instant of use.
    """

    name: str
    duration_s: float
    control_period_s: float
    sample_period_s: float = 0.1
    integration_step_s: float = 0.001
    neighbour_hold_s: float = 3.0
    reference: Trajectory
    reference_config: Mapping
    controller: ControllerGains
    robots: tuple[RobotSpec, ...]
    pairs: Mapping[tuple[int, int], PairConstants]
    divergence: DivergenceLimits = field(default_factory=DivergenceLimits)
    torque_loop: TorqueLoop = field(default_factory=TorqueLoop)
    neighbour_prediction: bool = False

    def __post_init__(self):
        # Time is k * control_period_s for integer k, so a trial and its samples
        # must fall on control instants; refuse that when the scenario is made
        # rather than when a run reaches its end.
        _whole_multiple(self.duration_s, self.control_period_s, 'duration_s')
        _whole_multiple(self.sample_period_s, self.control_period_s, 'sample_period_s')

    @property
    def n_periods(self):
        """int: Number of control periods in the trial."""
        return round(self.duration_s / self.control_period_s)

    @property
    def sample_every(self):
        """int: Control periods per recorded sample (at least 1)."""
        return round(self.sample_period_s / self.control_period_s)

    @property
    def substeps(self):
        """int: RK4 substeps per control period, so none exceeds ``integration_step_s``;
        with the torque loop at the robot, one per loop step."""
        if self.torque_loop.at_robot:
            return self.torque_loop.substeps(self.control_period_s)
        return substeps_for(self.control_period_s, self.integration_step_s)

    def robot(self, robot_id):
        """Return the robot with id ``robot_id``.

        Raises
        ------
        KeyError
            If there is no such robot.
        """
        for spec in self.robots:
            if spec.id == robot_id:
                return spec
        raise KeyError(f'scenario {self.name!r} has no robot {robot_id}')

    def pair(self, i, j):
        """Return the constants of robots ``i`` and ``j``, in either order.

        Raises
        ------
        KeyError
            If ``i == j`` or either robot is not in the scenario.
        """
        key = (i, j) if i < j else (j, i)
        try:
            return self.pairs[key]
        except KeyError:
            raise KeyError(f'scenario {self.name!r} has no pair of robots {i} and {j}') from None


def load_scenario(path):
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        If the file cannot be read, is not YAML, or is not a valid scenario; the
        message starts with the path.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f'{path}: cannot read the scenario: {err}') from err
    except yaml.YAMLError as err:
        raise ScenarioError(f'{path}: not valid YAML: {err}') from err
    return parse_scenario(data, source=str(path))


def parse_scenario(data, source='<scenario>'):
    """Validate a scenario given as plain data (what ``yaml.safe_load`` returns).

    Parameters
    ----------
    data : Mapping
        The scenario; see the module docstring for its form.
    source : str
        Where it came from, to start error messages with.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        If anything is malformed or breaks an assumption of the paper.
    """
    try:
        return _parse(data)
    except ScenarioError as err:
        raise ScenarioError(f'{source}: {err}') from err.__cause__


def _parse(data):
    top = expect_mapping(data, 'top level')
    check_keys(top, 'top level', _TOP_REQUIRED, _TOP_OPTIONAL)
    name = top['name']
    if not isinstance(name, str) or not name:
        raise ScenarioError(f'name: must be a non-empty string, got {describe(name)}')
    timing = {key: expect_number(top[key], key, positive=True)
              for key in ('duration_s', 'control_period_s', 'sample_period_s', 'integration_step_s',
                          'neighbour_hold_s')
              if key in top}
    reference_block = expect_mapping(top['reference'], 'reference')
    try:
        reference = from_config(reference_block)
    except TrajectoryError as err:
        text = str(err)
        # The trajectory module already names the block in most of its messages.
        raise ScenarioError(text if text.startswith('reference') else f'reference: {text}') from err
    controller = _controller(top['controller'])
    optional = {}
    if 'divergence' in top:
        optional['divergence'] = _divergence(top['divergence'])
    if 'torque_loop' in top:
        optional['torque_loop'] = parse_torque_loop(
            top['torque_loop'], timing['control_period_s'],
            timing.get('integration_step_s', Scenario.integration_step_s))
    if 'neighbour_prediction' in top:
        optional['neighbour_prediction'] = parse_prediction(top['neighbour_prediction'])
    defaults = {}
    if 'robot_defaults' in top:
        block = expect_mapping(top['robot_defaults'], 'robot_defaults')
        check_keys(block, 'robot_defaults', (), _ROBOT_SHARED_KEYS)
        defaults = _shared_robot_fields(block, 'robot_defaults')
    robots = _robots(top['robots'], defaults)
    check_offset_spacing(robots)
    pairs = _pairs(top.get('pairs', []), robots)
    check_initial_clearance(robots, pairs)
    check_k0(controller.k0, reference.max_speed)
    return Scenario(
        name=name,
        reference=reference,
        reference_config=MappingProxyType(copy.deepcopy(dict(reference_block))),
        controller=controller,
        robots=robots,
        pairs=MappingProxyType(pairs),
        **timing,
        **optional,
    )


def _controller(value):
    block = expect_mapping(value, 'controller')
    check_keys(block, 'controller', _CONTROLLER_KEYS)
    p = expect_integer(block['p'], 'controller.p')
    if p < _MIN_BUMP_ORDER:
        raise ScenarioError(
            f'bump order (21): controller.p = {p}, but beta_ij must be at least '
            f'{_MIN_BUMP_ORDER} times differentiable, p >= {_MIN_BUMP_ORDER} (all robots)')
    return ControllerGains(
        k0=expect_number(block['k0'], 'controller.k0', positive=True),
        k_phi=expect_number(block['k_phi'], 'controller.k_phi', positive=True),
        L_diag=expect_numbers(block['L_diag'], 'controller.L_diag', 2, positive=True),
        gamma_diag=expect_numbers(block['gamma_diag'], 'controller.gamma_diag', _THETA_SIZE, positive=True),
        p=p,
    )


def _divergence(value):
    block = expect_mapping(value, 'divergence')
    check_keys(block, 'divergence', (), _DIVERGENCE_KEYS)
    return DivergenceLimits(**{key: expect_number(item, f'divergence.{key}', positive=True)
                               for key, item in block.items()})


def _shared_robot_fields(block, where):
    """Check the ``robot_defaults`` keys present in ``block``; return their values.

    ``physical`` comes back as a dict of the entries given, so that a robot can
    override some of them and keep the others.
    """
    fields = {}
    for key in ('safety_radius_m', 'comm_radius_m'):
        if key in block:
            fields[key] = expect_number(block[key], f'{where}.{key}', positive=True)
    if 'physical' in block:
        physical = expect_mapping(block['physical'], f'{where}.physical')
        check_keys(physical, f'{where}.physical', (), _PHYSICAL_KEYS)
        fields['physical'] = {key: expect_number(item, f'{where}.physical.{key}')
                              for key, item in physical.items()}
    if 'theta_hat0' in block:
        fields['theta_hat0'] = expect_numbers(block['theta_hat0'], f'{where}.theta_hat0', _THETA_SIZE)
    if 'torque_limit_nm' in block:
        limit = block['torque_limit_nm']
        fields['torque_limit_nm'] = (
            None if limit is None else expect_number(limit, f'{where}.torque_limit_nm', positive=True))
    return fields


def _robots(value, defaults):
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f'robots: must be a list of robots, got {describe(value)}')
    if not value:
        raise ScenarioError('robots: a scenario needs at least one robot')
    first_index = {}
    robots = []
    for index, entry in enumerate(value):
        spec = _robot(entry, f'robots[{index}]', defaults)
        if spec.id in first_index:
            raise ScenarioError(
                f'robots: duplicate id {spec.id} (robots[{first_index[spec.id]}] and robots[{index}])')
        first_index[spec.id] = index
        robots.append(spec)
    return tuple(sorted(robots, key=lambda spec: spec.id))


def _robot(value, where, defaults):
    block = expect_mapping(value, where)
    if 'id' not in block:
        raise ScenarioError(f"{where}: missing key 'id'")
    robot_id = expect_integer(block['id'], f'{where}.id')
    if robot_id < 0:
        raise ScenarioError(f'{where}.id: must not be negative (it names ROS namespaces), got {robot_id}')
    where = f'robot {robot_id}'
    check_keys(block, where, _ROBOT_OWN_KEYS, _ROBOT_SHARED_KEYS)
    own = _shared_robot_fields(block, where)
    fields = {**defaults, **own}
    if 'physical' in defaults or 'physical' in own:
        fields['physical'] = {**defaults.get('physical', {}), **own.get('physical', {})}
    for key in _ROBOT_SHARED_REQUIRED:
        if key not in fields:
            raise ScenarioError(f'{where}: missing key {key!r} (give it on the robot or in robot_defaults)')
    missing = [key for key in _PHYSICAL_KEYS if key not in fields['physical']]
    if missing:
        raise ScenarioError(
            f'{where}.physical: missing key {quote_names(missing)} (give it on the robot or in robot_defaults)')
    try:
        physical = PhysicalParams(**fields['physical'])
    except PhysicsError as err:
        raise ScenarioError(f'{where}.physical: {err}') from err
    safety, comm = fields['safety_radius_m'], fields['comm_radius_m']
    if comm <= safety:
        raise ScenarioError(
            f'communication radius (Assumption 1.1): robot {robot_id} has comm_radius_m = {comm:g} m, '
            f'not more than safety_radius_m = {safety:g} m')
    return RobotSpec(
        id=robot_id,
        offset=expect_numbers(block['offset_m'], f'{where}.offset_m', 2),
        initial_pose=expect_numbers(block['initial_pose'], f'{where}.initial_pose', 3),
        safety_radius=safety,
        comm_radius=comm,
        physical=physical,
        theta_hat0=fields['theta_hat0'],
        torque_limit=fields.get('torque_limit_nm'),
    )


def _pairs(value, robots):
    """Pair constants for every pair of robots, defaults filled in, each checked."""
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f'pairs: must be a list of pair entries, got {describe(value)}')
    known = {spec.id for spec in robots}
    overrides = {}
    entry_of = {}
    for index, entry in enumerate(value):
        where = f'pairs[{index}]'
        block = expect_mapping(entry, where)
        check_keys(block, where, ('ids',), _PAIR_OPTIONAL)
        ids = block['ids']
        if not isinstance(ids, (list, tuple)) or len(ids) != 2:
            raise ScenarioError(f'{where}.ids: must be a list of two robot ids, got {describe(ids)}')
        i, j = (expect_integer(item, f'{where}.ids[{k}]') for k, item in enumerate(ids))
        if i == j:
            raise ScenarioError(f'{where}.ids: names robot {i} twice; a pair needs two robots')
        for robot_id in (i, j):
            if robot_id not in known:
                raise ScenarioError(f'{where}.ids: there is no robot {robot_id} (pair {i}, {j})')
        key = (min(i, j), max(i, j))
        if key in entry_of:
            raise ScenarioError(
                f'{where}: robots {key[0]} and {key[1]} already have constants in pairs[{entry_of[key]}]')
        entry_of[key] = index
        overrides[key] = {name: expect_number(block[name], f'{where}.{name}', positive=True)
                          for name in _PAIR_OPTIONAL if name in block}
    pairs = {}
    for k, ri in enumerate(robots):
        for rj in robots[k + 1:]:
            key = (ri.id, rj.id)
            widest = default_pair_constants(ri.safety_radius, rj.safety_radius,
                                            ri.comm_radius, rj.comm_radius, ri.offset, rj.offset)
            chosen = overrides.get(key, {})
            constants = PairConstants(a=chosen.get('a_m', widest.a), b=chosen.get('b_m', widest.b))
            check_pair(ri.id, rj.id, constants, widest, set(chosen))
            pairs[key] = constants
    return pairs


def _whole_multiple(value, unit, key):
    ratio = value / unit
    count = round(ratio)
    if count < 1 or abs(ratio - count) > _WHOLE_TOLERANCE * ratio:
        raise ScenarioError(
            f'{key} = {value:g} s is not a whole number (at least 1) of control periods '
            f'(control_period_s = {unit:g} s)')
    return count
