from setuptools import find_packages, setup

package_name = 'formation_loops'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Formation control project',
    maintainer_email='formation@example.org',
    description="The loops beside a robot's motors and the math both sides of a robot share",
    license='Apache-2.0',
    entry_points={
        'formation_loops.robot_loops': [
            'formation_torque = formation_loops.torque_loop:FormationTorqueLoop',
        ],
    },
)
