"""What a seed draws: the initial poses and the true physical parameters of the robots.

A seed draws from its own generator (``numpy.random.default_rng(seed)``) and from
nothing else, in a fixed order: first the physical parameters, robot by robot, key
by key in sorted order; then, attempt after attempt, every robot's position and
then every robot's heading, until the poses meet the paper's initial clearance (7)
for the pair constants ``a_ij``
(:func:`formation_lab.assumptions.check_initial_clearance`). So a seed
draws the same start in every cell whose robots are the same (same ids, slots,
base poses and pair constants), whatever the controller, the radio or the period:
the runs of two controllers on one seed are paired.
"""

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from formation_lab.assumptions import check_initial_clearance
from formation_controller.config_fields import ScenarioError


class DrawError(ValueError):
    """No start meeting the initial clearance was drawn within the allowed draws."""


@dataclass(frozen=True)
class Start:
    """A seed's start.

    Attributes
    ----------
    poses : tuple of (float, float, float)
        ``(x, y, yaw)`` per robot, in the order of the robots given.
    physical : tuple of dict
        ``{key: value}`` of the drawn physical parameters per robot (empty if none).
    draws : int
        Attempts it took (0 when nothing was drawn).
    """

    poses: tuple
    physical: tuple
    draws: int


def draw_start(draw, seed, robots, start_point, pair_a, max_draws):
    """Draw the start of ``seed``.

    Parameters
    ----------
    draw : formation_studies.study_spec.Draw
    seed : int
    robots : sequence of (int, (float, float), (float, float, float))
        ``(id, offset l_i, base pose)`` per robot, ascending id; the base pose is the
        base scenario's, or the reference's start with its heading when the robot
        is not in the base scenario.
    start_point : (float, float)
        q_od(0) [m]: the slots are ``q_od(0) + l_i``.
    pair_a : Mapping
        ``{(i, j): a_ij}`` for every pair ``i < j``.
    max_draws : int

    Returns
    -------
    Start

    Raises
    ------
    DrawError
        If ``max_draws`` attempts all broke the initial clearance.
    """
    rng = np.random.default_rng(seed)
    physical = tuple({key: float(rng.uniform(lo, hi)) for key, lo, hi in draw.physical}
                     for _ in robots)
    base = tuple(tuple(float(v) for v in pose) for _, _, pose in robots)
    if draw.positions is None and draw.heading is None:
        return Start(base, physical, 0)
    pairs = {key: SimpleNamespace(a=a) for key, a in pair_a.items()}
    for attempt in range(1, max_draws + 1):
        xy = [_position(draw.positions, rng, offset, pose, start_point)
              for _, offset, pose in robots]
        yaw = [_heading(draw.heading, rng, pose[2]) for _, _, pose in robots]
        poses = tuple((x, y, h) for (x, y), h in zip(xy, yaw))
        stand_ins = [SimpleNamespace(id=robot_id, initial_pose=pose)
                     for (robot_id, _, _), pose in zip(robots, poses)]
        try:
            check_initial_clearance(stand_ins, pairs)
        except ScenarioError:
            continue
        return Start(poses, physical, attempt)
    raise DrawError(f'seed {seed}: none of {max_draws} drawn starts meets the initial '
                    'clearance (7); widen the region or radius, or space the slots')


def _disc(rng, radius):
    r = radius * math.sqrt(rng.uniform())
    angle = rng.uniform(0.0, 2.0 * math.pi)
    return r * math.cos(angle), r * math.sin(angle)


def _position(positions, rng, offset, pose, start_point):
    if positions is None:
        return pose[0], pose[1]
    mode, value = positions
    if mode == 'region':
        (x_lo, x_hi), (y_lo, y_hi) = value
        return float(rng.uniform(x_lo, x_hi)), float(rng.uniform(y_lo, y_hi))
    if mode == 'around_initial_m':
        centre = pose[0], pose[1]
    elif mode == 'around_slots_m':
        centre = start_point[0] + offset[0], start_point[1] + offset[1]
    else:
        # The slot across the formation's centre: every robot crosses the formation.
        centre = start_point[0] - offset[0], start_point[1] - offset[1]
    dx, dy = _disc(rng, value)
    return centre[0] + dx, centre[1] + dy


def _heading(heading, rng, base_yaw):
    if heading is None:
        return base_yaw
    mode, value = heading
    if mode == 'uniform_rad':
        return float(rng.uniform(*value))
    return base_yaw + float(rng.uniform(-value, value))
