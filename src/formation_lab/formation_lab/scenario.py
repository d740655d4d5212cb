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
    neighbour_speed_bound_mps: 1.0   # optional, this default (the memory's range test)
    torque_loop: {at: controller, period_s: 0.001}   # optional, this default
    neighbour_prediction: false   # optional, this default
    robot_namespace: /robot_{id}  # optional, this default: each robot's ROS namespace
    reference: {type: circle, center_m: [0.0, 0.0], radius_m: 15.0, speed_mps: 0.5}
    controller: {k0: 0.9, k_phi: 1.0, L_diag: [20.0, 20.0],
                 gamma_diag: [2, 2, 2, 2, 2, 2], p: 3}
                                  # optional type: do_backstepping (default, the paper's
                                  # law), barrier_qp or potential_field; every gain of a
                                  # type has a default (these for do_backstepping; the
                                  # baselines': formation_controller.baselines), so
                                  # {type: barrier_qp} is a whole block, and a type
                                  # refuses the keys of the others
    divergence: {max_speed_mps: 20.0, max_yaw_rate_radps: 60.0}   # optional
    robot_defaults:               # optional; every key may be set per robot instead
      safety_radius_m: 1.0
      comm_radius_m: 6.0
      physical: {r: 0.15, b: 0.75, a: 0.3, mc: 30.0, mw: 1.0, Ic: 15.625,
                 Iw: 0.005, Im: 0.0025, d11: 5.0, d22: 5.0}
      theta_hat0: [0, 0, 0, 0, 0, 0]
      torque_limit_nm: null       # optional, per wheel; null = unbounded
      torque_sanity_bound_nm: 1.0e6   # optional, per wheel, above torque_limit_nm: a
                                  # command beyond it is refused (formation_robot.command_guard)
      output: wheel_torque        # optional: wheel_torque, or velocity (a velocity-
                                  # controlled robot: formation_controller.velocity_output)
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
import dataclasses
from dataclasses import dataclass, field
from collections.abc import Mapping
from types import MappingProxyType

from reference_generator.trajectories import Trajectory, TrajectoryError, from_config
from robot_sim_node.physics import substeps_for

from formation_common import names
from formation_common.bounded_yaml import YamlError, read_yaml_file
from formation_lab.assumptions import (
    check_initial_clearance, check_k0, check_offset_spacing, check_pair)
from formation_controller.config_fields import (
    ScenarioError, check_keys, describe, expect_integer, expect_mapping, expect_number,
    expect_numbers)
from formation_controller.baselines import (
    CONTROLLER_TYPES, PAPER_LAW, check_baseline, is_baseline, parse_baseline)
from formation_controller.law import ControllerGains
from formation_controller.neighbours import SPEED_BOUND_MPS
from formation_controller.pairs import PairConstants, default_pair_constants
from formation_controller.realization import TorqueLoop, parse_prediction, parse_torque_loop
from formation_lab.robot_spec import (
    ROBOT_SHARED_KEYS, THETA_SIZE, RobotSpec, parse_robots, shared_robot_fields)

#: Bounds of what a scenario may ask for, so a typing slip (``duration_s: 1e12``)
#: is refused instead of allocating without end: a day of trial time and ten
#: million control periods (the robots are bounded in robot_spec).
MAX_DURATION_S = 86_400.0
MAX_PERIODS = 10_000_000
_TOP_REQUIRED = ('name', 'duration_s', 'control_period_s', 'reference', 'controller', 'robots')
_TOP_OPTIONAL = ('sample_period_s', 'integration_step_s', 'neighbour_hold_s',
                 'neighbour_speed_bound_mps', 'divergence',
                 'robot_defaults', 'pairs', 'torque_loop', 'neighbour_prediction',
                 'robot_namespace')
_CONTROLLER_KEYS = ('k0', 'k_phi', 'L_diag', 'gamma_diag', 'p')
# The paper's gains when a do_backstepping block leaves them out (the shipped swap4's).
_LAW_DEFAULTS = {'k0': 0.9, 'k_phi': 1.0, 'L_diag': [20.0, 20.0], 'gamma_diag': [2.0] * 6,
                 'p': 3}
_DIVERGENCE_KEYS = ('max_speed_mps', 'max_yaw_rate_radps')
# A simulated robot takes torques or a velocity set point; the effort output is for a
# controller beside ros2_control on a real robot's own computer.
_PAIR_OPTIONAL = ('a_m', 'b_m')
# Bump functions smoother than C^3 are needed: alpha_w_dot differentiates beta'''.
_MIN_BUMP_ORDER = 3
# Relative slack when asking whether one period is a whole number of another: the
# ratio of two decimal floats such as 150 / 0.01 is off by a few ulps.
_WHOLE_TOLERANCE = 1e-9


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
    neighbour_speed_bound_mps : float
        The fastest a neighbour is taken to move between hearings [m/s]: a
        remembered one that may have left the radio range is forgotten
        (:mod:`formation_controller.neighbours`).
    reference : Trajectory
        The common reference q_od(t).
    reference_config : Mapping
        The ``reference`` block as written, to pass on in parameter files.
    controller : ControllerGains or a baseline's gains
        Gains of the law (``controller.type: do_backstepping``, the default), or of a
        baseline of :mod:`formation_controller.baselines`.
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
    robot_namespace : str
        The format of each robot's ROS namespace, ``{id}`` its id
        (:func:`formation_common.names.namespace_format_refusal`).
    """

    name: str
    duration_s: float
    control_period_s: float
    sample_period_s: float = 0.1
    integration_step_s: float = 0.001
    neighbour_hold_s: float = 3.0
    neighbour_speed_bound_mps: float = SPEED_BOUND_MPS
    reference: Trajectory
    reference_config: Mapping
    controller: object
    robots: tuple[RobotSpec, ...]
    pairs: Mapping[tuple[int, int], PairConstants]
    divergence: DivergenceLimits = field(default_factory=DivergenceLimits)
    torque_loop: TorqueLoop = field(default_factory=TorqueLoop)
    neighbour_prediction: bool = False
    robot_namespace: str = names.ROBOT_NAMESPACE_FORMAT

    def __post_init__(self):
        # Time is k * control_period_s for integer k, so a trial and its samples
        # must fall on control instants; refuse that when the scenario is made
        # rather than when a run reaches its end.
        _whole_multiple(self.duration_s, self.control_period_s, 'duration_s')
        _whole_multiple(self.sample_period_s, self.control_period_s, 'sample_period_s')

    @property
    def robot_names(self):
        """:class:`formation_common.names.RobotNames` of the robots' namespaces."""
        return names.RobotNames(self.robot_namespace)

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
        If the file cannot be read within the bounds of
        :func:`formation_common.bounded_yaml.read_yaml_file` (a regular file, at most
        1 MiB, aliases expanding to at most 100,000 nodes), is not YAML, or is not a
        valid scenario; the message is one line that starts with the path.
    """
    try:
        data = read_yaml_file(path)
    except YamlError as err:
        raise ScenarioError(str(err)) from None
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
                          'neighbour_hold_s', 'neighbour_speed_bound_mps')
              if key in top}
    _check_size(timing)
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
    if 'robot_namespace' in top:
        refused = names.namespace_format_refusal(top['robot_namespace'])
        if refused:
            raise ScenarioError(f'robot_namespace: {refused}')
        optional['robot_namespace'] = top['robot_namespace']
    defaults = {}
    if 'robot_defaults' in top:
        block = expect_mapping(top['robot_defaults'], 'robot_defaults')
        check_keys(block, 'robot_defaults', (), ROBOT_SHARED_KEYS)
        defaults = shared_robot_fields(block, 'robot_defaults')
    robots = parse_robots(top['robots'], defaults)
    if is_baseline(controller):
        # A kinematic baseline drives each robot through its own wheel-speed loop.
        robots = tuple(dataclasses.replace(spec, output='velocity') for spec in robots)
    check_offset_spacing(robots)
    pairs = _pairs(top.get('pairs', []), robots)
    check_initial_clearance(robots, pairs)
    if is_baseline(controller):
        check_baseline(controller, pairs)
    else:
        check_k0(controller.k0, reference.max_speed)
    _check_realization(optional.get('torque_loop'), robots, controller)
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


def _check_realization(torque_loop, robots, controller):
    if torque_loop is not None and torque_loop.at_robot and is_baseline(controller):
        raise ScenarioError('torque_loop.at: robot runs the torque law (38) beside the robot; '
                            'a kinematic baseline has none (its robots are velocity-controlled)')
    # A velocity-controlled robot's own wheel-speed loop takes the torque loop's place.
    if torque_loop is not None and torque_loop.at_robot:
        velocity = [spec.id for spec in robots if spec.output == 'velocity']
        if velocity:
            raise ScenarioError(f'torque_loop.at: robot needs robots driven by torques; robots '
                                f'{velocity} have output: velocity, whose own wheel-speed loop '
                                'replaces the torque loop')


def _check_size(timing):
    duration = timing['duration_s']
    if duration > MAX_DURATION_S:
        raise ScenarioError(f'duration_s = {duration:g} s is more than the {MAX_DURATION_S:g} s '
                            'a scenario may last')
    periods = duration / timing['control_period_s']
    if periods > MAX_PERIODS:
        raise ScenarioError(f'duration_s / control_period_s = {periods:.4g} periods, more than '
                            f'the {MAX_PERIODS:g} a trial may hold')


def _controller(value):
    block = expect_mapping(value, 'controller')
    kind = block.get('type', PAPER_LAW)
    if kind not in CONTROLLER_TYPES:
        raise ScenarioError(f'controller.type: must be one of {", ".join(CONTROLLER_TYPES)}, '
                            f'got {describe(kind)}')
    if kind != PAPER_LAW:
        return parse_baseline(block, kind)
    check_keys(block, 'controller', (), ('type', *_CONTROLLER_KEYS))
    block = {**_LAW_DEFAULTS, **block}
    p = expect_integer(block['p'], 'controller.p')
    if p < _MIN_BUMP_ORDER:
        raise ScenarioError(
            f'bump order (21): controller.p = {p}, but beta_ij must be at least '
            f'{_MIN_BUMP_ORDER} times differentiable, p >= {_MIN_BUMP_ORDER} (all robots)')
    return ControllerGains(
        k0=expect_number(block['k0'], 'controller.k0', positive=True),
        k_phi=expect_number(block['k_phi'], 'controller.k_phi', positive=True),
        L_diag=expect_numbers(block['L_diag'], 'controller.L_diag', 2, positive=True),
        gamma_diag=expect_numbers(block['gamma_diag'], 'controller.gamma_diag', THETA_SIZE, positive=True),
        p=p,
    )


def _divergence(value):
    block = expect_mapping(value, 'divergence')
    check_keys(block, 'divergence', (), _DIVERGENCE_KEYS)
    return DivergenceLimits(**{key: expect_number(item, f'divergence.{key}', positive=True)
                               for key, item in block.items()})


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
