from glob import glob

from setuptools import find_packages, setup

package_name = 'robot_sim_node'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Formation control project',
    maintainer_email='formation@example.org',
    description='Wheel-level unicycle dynamics',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'robot_sim = robot_sim_node.sim_node:main',
            'range_relay = robot_sim_node.relay_node:main',
            'lockstep_clock = robot_sim_node.clock_node:main',
        ],
        'formation_common.robot_loops': [
            'wheel_speed_pi = robot_sim_node.wheel_speed_loop:WheelSpeedPI',
        ],
    },
)
