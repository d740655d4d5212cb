"""The URDF of the simulated robot, built from its physical parameters.

What robot_state_publisher and RViz need to draw a robot of the scenario: a body,
two driven wheels and a caster, with the masses and inertias of eq. (1)-(3). Link
names carry no namespace: robot_state_publisher's ``frame_prefix`` (``robot_1/``)
makes them the robot's frames, matching the odometry's ``robot_1/base_link``. The
wheel joints are named as everywhere in the project (``right_wheel_joint`` is wheel
1, at ``y = -b``), so the ``joint_states`` the dynamics node publishes move them.

``base_link`` is at the axle midpoint P0 (x forward, z up, REP-103), on the ground
plane's height plus the wheel radius; the centre of mass is ``a`` ahead of it.

This module imports neither rclpy nor message types.
"""

from xml.sax.saxutils import quoteattr

from formation_common.names import WHEEL_JOINTS

#: Drawing sizes that the dynamics do not fix [m]: the body's length and height,
#: and the wheels' width.
BODY_LENGTH_M = 1.2
BODY_HEIGHT_M = 0.2
WHEEL_WIDTH_M = 0.08


def wheel_frames(params):
    """``[(joint, child link, (x, y, z))]`` of the wheels, in the order of
    :data:`formation_common.names.WHEEL_JOINTS`: each turns about its own y axis, at
    ``y = -+b`` from ``base_link``."""
    return [(joint, joint.replace('_joint', ''), (0.0, side * params.b, 0.0))
            for joint, side in zip(WHEEL_JOINTS, (-1.0, 1.0))]


def fixed_frames(params):
    """``[(child link, (x, y, z))]`` of the links fixed to ``base_link`` (the caster),
    what ``/tf_static`` holds."""
    caster_r = params.r / 2.0
    return [('caster', (BODY_LENGTH_M / 2 - caster_r, 0.0, caster_r - params.r))]


def robot_urdf(params, name='formation_robot'):
    """The URDF (a string) of a robot with :class:`robot_sim_node.physics.PhysicalParams`
    ``params``."""
    r, b, a = params.r, params.b, params.a
    # The planar dynamics fix only the inertias about the axes they turn on (the
    # body's about z, a wheel's about its axle and about a diameter); the body's
    # about x and y are drawing values.
    caster_r = r / 2.0
    width = 2.0 * b - WHEEL_WIDTH_M
    body = (f'<box size="{BODY_LENGTH_M:g} {width:g} {BODY_HEIGHT_M:g}"/>')
    parts = [
        f'<robot name={quoteattr(name)}>',
        '  <link name="base_link">',
        f'    <visual><origin xyz="0 0 {BODY_HEIGHT_M / 2:g}"/><geometry>{body}</geometry>'
        '</visual>',
        f'    <inertial><origin xyz="{a:g} 0 0"/><mass value="{params.mc:g}"/>'
        f'{_inertia(params.Ic / 2, params.Ic / 2, params.Ic)}</inertial>',
        '  </link>',
    ]
    for joint, link, (x, y, z) in wheel_frames(params):
        parts += [
            f'  <link name="{link}">',
            '    <visual><origin rpy="1.5707963267948966 0 0"/><geometry>'
            f'<cylinder radius="{r:g}" length="{WHEEL_WIDTH_M:g}"/></geometry></visual>',
            f'    <inertial><mass value="{params.mw:g}"/>'
            f'{_inertia(params.Im, params.Iw, params.Im)}</inertial>',
            '  </link>',
            f'  <joint name="{joint}" type="continuous">',
            f'    <parent link="base_link"/><child link="{link}"/>',
            f'    <origin xyz="{x:g} {y:g} {z:g}"/><axis xyz="0 1 0"/>',
            '  </joint>',
        ]
    ((caster, (x, y, z)),) = fixed_frames(params)
    parts += [
        f'  <link name="{caster}">',
        f'    <visual><geometry><sphere radius="{caster_r:g}"/></geometry></visual>',
        '  </link>',
        f'  <joint name="{caster}_joint" type="fixed">',
        f'    <parent link="base_link"/><child link="{caster}"/>',
        f'    <origin xyz="{x:g} {y:g} {z:g}"/>',
        '  </joint>',
        '</robot>',
    ]
    return '\n'.join(parts) + '\n'


def _inertia(ixx, iyy, izz):
    return (f'<inertia ixx="{ixx:g}" ixy="0" ixz="0" iyy="{iyy:g}" iyz="0" '
            f'izz="{izz:g}"/>')
