"""The URDF of the simulated robot: the joints the dynamics node names, the geometry
and the masses of the scenario's physical parameters."""

import xml.etree.ElementTree as ET

from formation_common.codecs import WHEELS
from robot_sim_node.physics import PhysicalParams
from robot_sim_node.urdf import robot_urdf

PARAMS = PhysicalParams(r=0.15, b=0.75, a=0.3, mc=30.0, mw=1.0, Ic=15.625, Iw=0.005,
                        Im=0.0025, d11=5.0, d22=5.0)


def test_the_wheel_joints_are_the_ones_joint_states_moves():
    robot = ET.fromstring(robot_urdf(PARAMS))
    joints = {j.get('name'): j for j in robot.iter('joint')}
    assert {j.get('name') for j in robot.iter('joint') if j.get('type') == 'continuous'} \
        == set(WHEELS)
    # Wheel 1 (right) sits at y = -b, wheel 2 (left) at y = +b; both turn about y.
    assert joints['right_wheel_joint'].find('origin').get('xyz') == '0 -0.75 0'
    assert joints['left_wheel_joint'].find('origin').get('xyz') == '0 0.75 0'
    assert all(joints[w].find('axis').get('xyz') == '0 1 0' for w in WHEELS)
    assert joints['caster_joint'].get('type') == 'fixed'


def test_masses_inertias_and_sizes_come_from_the_parameters():
    robot = ET.fromstring(robot_urdf(PARAMS))
    links = {link.get('name'): link for link in robot.iter('link')}
    assert set(links) == {'base_link', 'right_wheel', 'left_wheel', 'caster'}
    body = links['base_link'].find('inertial')
    assert float(body.find('mass').get('value')) == 30.0
    assert float(body.find('inertia').get('izz')) == 15.625
    assert body.find('origin').get('xyz') == '0.3 0 0'
    wheel = links['right_wheel']
    assert float(wheel.find('inertial/mass').get('value')) == 1.0
    assert float(wheel.find('inertial/inertia').get('iyy')) == 0.005
    assert float(wheel.find('visual/geometry/cylinder').get('radius')) == 0.15
    # The caster touches the ground plane the wheels stand on (z = -r).
    caster = ET.fromstring(robot_urdf(PARAMS)).find("joint[@name='caster_joint']/origin")
    z = float(caster.get('xyz').split()[2])
    caster_radius = 0.075
    assert abs((z - caster_radius) - (-0.15)) < 1e-12
