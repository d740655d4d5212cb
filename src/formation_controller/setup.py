from glob import glob

from setuptools import find_packages, setup

package_name = 'formation_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Formation control project',
    maintainer_email='formation@example.org',
    description='Distributed formation-tracking controller for unicycle robots with wheel dynamics and limited communication ranges',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'formation_controller = formation_controller.node:main',
        ],
        # The robot-side loops this package offers, loaded by name by the dynamics
        # node (formation_common.robot_loop), which never imports this package.
        'formation_common.robot_loops': [
            'formation_torque = formation_controller.robot_loop:FormationTorqueLoop',
        ],
    },
)
