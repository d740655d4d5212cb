from glob import glob

from setuptools import find_packages, setup

package_name = 'formation_lab'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + package_name + '/config', glob('config/*.rviz') + glob('config/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Formation control project',
    maintainer_email='formation@example.org',
    description='The ROS-free laboratory the runner, the studies and the benchmarks share',
    license='Apache-2.0',
)
