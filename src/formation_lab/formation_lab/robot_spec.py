"""The robots of a scenario: :class:`RobotSpec` and the parsing of the ``robots`` list
and the ``robot_defaults`` block (see :mod:`formation_lab.scenario` for the
file form)."""

from dataclasses import dataclass

from formation_controller.config_fields import (
    ScenarioError, check_keys, describe, expect_integer, expect_mapping, expect_number,
    expect_numbers, quote_names)
from formation_robot.command_guard import TORQUE_SANITY_BOUND_NM, check_sanity_bound
from robot_sim_node.physics import PhysicalParams, PhysicsError

#: The 200 robots the range relay is measured at: a scenario holds at most these.
MAX_ROBOTS = 200
#: Entries of Theta (36).
THETA_SIZE = 6
_ROBOT_OWN_KEYS = ('id', 'offset_m', 'initial_pose')
ROBOT_SHARED_KEYS = ('safety_radius_m', 'comm_radius_m', 'physical', 'theta_hat0',
                      'torque_limit_nm', 'torque_sanity_bound_nm', 'output')
_SIMULATED_OUTPUTS = ('wheel_torque', 'velocity')
_ROBOT_SHARED_REQUIRED = ('safety_radius_m', 'comm_radius_m', 'physical', 'theta_hat0')
_PHYSICAL_KEYS = ('r', 'b', 'a', 'mc', 'mw', 'Ic', 'Iw', 'Im', 'd11', 'd22')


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
        A torque beyond it is clipped (the motor saturates).
    torque_sanity_bound : float
        Per-wheel sanity bound [N m], above ``torque_limit``: a torque command beyond
        it is refused and the last accepted one applied instead
        (:mod:`formation_robot.command_guard`). It always exists.
    output : str
        What its controller sends it: ``'wheel_torque'`` (the torque law drives the
        wheels) or ``'velocity'`` (``alpha_v``, ``alpha_w`` to the robot's own
        wheel-speed loop).
    """

    id: int
    offset: tuple[float, float]
    initial_pose: tuple[float, float, float]
    safety_radius: float
    comm_radius: float
    physical: PhysicalParams
    theta_hat0: tuple[float, ...]
    torque_limit: float | None = None
    output: str = 'wheel_torque'
    torque_sanity_bound: float = TORQUE_SANITY_BOUND_NM


def shared_robot_fields(block, where):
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
        fields['theta_hat0'] = expect_numbers(block['theta_hat0'], f'{where}.theta_hat0', THETA_SIZE)
    if 'torque_limit_nm' in block:
        limit = block['torque_limit_nm']
        fields['torque_limit_nm'] = (
            None if limit is None else expect_number(limit, f'{where}.torque_limit_nm', positive=True))
    if 'torque_sanity_bound_nm' in block:
        # No null here: the bound always exists.
        fields['torque_sanity_bound_nm'] = expect_number(
            block['torque_sanity_bound_nm'], f'{where}.torque_sanity_bound_nm', positive=True)
    if 'output' in block:
        if block['output'] not in _SIMULATED_OUTPUTS:
            raise ScenarioError(f'{where}.output: must be one of {", ".join(_SIMULATED_OUTPUTS)}, '
                                f'got {describe(block["output"])}')
        fields['output'] = block['output']
    return fields


def parse_robots(value, defaults):
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f'robots: must be a list of robots, got {describe(value)}')
    if not value:
        raise ScenarioError('robots: a scenario needs at least one robot')
    if len(value) > MAX_ROBOTS:
        raise ScenarioError(f'robots: {len(value)} robots, more than the {MAX_ROBOTS} a scenario '
                            'may hold')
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
    check_keys(block, where, _ROBOT_OWN_KEYS, ROBOT_SHARED_KEYS)
    own = shared_robot_fields(block, where)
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
    limit = fields.get('torque_limit_nm')
    bound = fields.get('torque_sanity_bound_nm', TORQUE_SANITY_BOUND_NM)
    try:
        check_sanity_bound(bound, limit)
    except ValueError as err:
        raise ScenarioError(f'{where}.torque_sanity_bound_nm: {err}') from None
    return RobotSpec(
        id=robot_id,
        offset=expect_numbers(block['offset_m'], f'{where}.offset_m', 2),
        initial_pose=expect_numbers(block['initial_pose'], f'{where}.initial_pose', 3),
        safety_radius=safety,
        comm_radius=comm,
        physical=physical,
        theta_hat0=fields['theta_hat0'],
        torque_limit=limit,
        output=fields.get('output', 'wheel_torque'),
        torque_sanity_bound=bound,
    )
