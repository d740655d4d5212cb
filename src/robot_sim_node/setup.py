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
    description='The simulated robot: true wheel-level physics and the plant node',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'robot_sim = robot_sim_node.sim_node:main',
        ],
        # Loaded by name (formation_loops.robot_loop), the way a real robot's loop is.
        'formation_loops.robot_loops': [
            'wheel_speed_pi = robot_sim_node.wheel_speed_loop:WheelSpeedPI',
        ],
    },
)
