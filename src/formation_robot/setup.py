from setuptools import find_packages, setup

package_name = 'formation_robot'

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
    entry_points={'console_scripts': ['robot_side = formation_robot.node:main']},
    maintainer='Formation control project',
    maintainer_email='formation@example.org',
    description="What runs beside a robot's motors: the robot-side runtime and its node",
    license='Apache-2.0',
)
